"""Experiment runners on top of every package: a climb in the sim through the whole graph
(:mod:`.sim_run`, ``geotruss-sim-run``), along the CAN path (:mod:`.hil_run`,
``geotruss-hil-run``, with :mod:`.hil_node`), and the closed-loop controller benchmark
(:mod:`.controller_benchmark`, ``geotruss-control-benchmark``)."""
