"""GeoTrussRover controller: contact-phase sequencer and QP tracking controller (Sec. 3.6).

ROS-free core (tested with pytest alone):

- :mod:`.qp_problem` -- the physical QP of one cycle (input box, load guard, task reference);
- :mod:`.support_constraints` -- the support inequalities, one labelled row each;
- :mod:`.qp` -- eq. (qp) as inspectable data (:class:`~.qp.QPData`) and its three formulations
  PG-QP / PS-QP / RF-QP, each with one warm-started proxsuite dense QP object;
- :mod:`.measurement_filter` -- the command-predicted length filter all three share;
- :mod:`.plan_checks` -- plan validation and the surface under each wheel of a knot;
- :mod:`.task_error` -- reference minus measured task outputs (rotation rows a rotation vector);
- :mod:`.sequencer` -- contact-phase state machine, progress s, l_ref(s, H);
- :mod:`.metrics` -- E_perp/E, saturation, per-run accumulators;
- :mod:`.controller_core` -- :class:`~.controller_core.ControllerCore`: watchdog, plan handling,
  one cycle;
- :mod:`.config` -- parameter schema (``config/controller.yaml``) and ControllerConfig;
- :mod:`.kinematic_robot` -- synthetic plans and kinematic robots for tests and the benchmark.

ROS side: :mod:`.controller_node` (``geotruss-controller-node``); the closed-loop benchmark
``geotruss-control-benchmark`` is :mod:`geotruss_experiments.controller_benchmark`.  Importing
this package imports nothing heavy.
"""
