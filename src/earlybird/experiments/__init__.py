"""Reproducible experiments: definitions, a resumable runner, a results store, reports."""

from earlybird.experiments.spec import Experiment, list_experiments, load_experiment
from earlybird.experiments.store import ResultStore

__all__ = ["Experiment", "ResultStore", "list_experiments", "load_experiment"]
