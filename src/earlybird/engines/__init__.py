"""The glue to the compiled engines that solvers and bounds share: HiGHS
(:mod:`~earlybird.engines.highs`: models, interruptible runs, the banner)
and numba's cache of the compiled kernels (:mod:`~earlybird.engines.numba_cache`)."""
