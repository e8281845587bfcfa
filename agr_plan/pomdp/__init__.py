"""POMDP export of P_AGR and the SARSOP bridge (docs/design.md §6).

* :mod:`~agr_plan.pomdp.flat` -- the reachable flat model (stationary or
  time-indexed) with readable names and index maps back to the model;
* :mod:`~agr_plan.pomdp.cassandra` / :mod:`~agr_plan.pomdp.pomdpx` --
  writers of the ``.pomdp`` and ``.pomdpx`` formats SARSOP's ``pomdpsol``
  reads;
* :mod:`~agr_plan.pomdp.reader` and :mod:`~agr_plan.pomdp.evaluate` -- a
  ``.pomdp`` reader and the exact finite-horizon value of a flat model;
* :mod:`~agr_plan.pomdp.policy` and :mod:`~agr_plan.pomdp.sarsop` -- SARSOP's
  alpha-vector policy files and the ``pomdpsol`` runner;
* :mod:`~agr_plan.pomdp.export` -- the export and the SARSOP run beside a
  search (``agr-plan solve --export-pomdp / --sarsop``, ``agr-plan export``);
* :mod:`~agr_plan.pomdp.bridge` -- SARSOP as a solver (``solver="sarsop"``):
  its policy on AGR beliefs.

Only the SARSOP runner needs an external binary.
"""

from agr_plan.pomdp.flat import END, FlatPomdp, IndexMaps, flatten

__all__ = ["END", "FlatPomdp", "IndexMaps", "flatten"]
