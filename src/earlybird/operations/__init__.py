"""Operating a mission: planning it (:mod:`~earlybird.operations.planning`),
replanning it between rounds from what happened
(:mod:`~earlybird.operations.replan`), and flying it under faults in
simulation (:mod:`~earlybird.operations.simulate`)."""
