"""Reproducible experiments: definitions, a resumable runner, a results store, reports."""

from earlybird.experiments.spec import Experiment, load_experiment, list_experiments
from earlybird.experiments.store import ResultStore

__all__ = ["Experiment", "ResultStore", "list_experiments", "load_experiment"]
