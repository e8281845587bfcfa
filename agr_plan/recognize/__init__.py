"""Passive goal recognition as planning (Ramírez & Geffner 2009, 2010).

``agr-plan recognize``: load the benchmark files (:mod:`loader`,
:mod:`observations`), compile the observations into the grounded task
(:mod:`embed`), compute c(G, O) and c(G, ¬O) with an optimal planner
(:mod:`planners`: built-in A* with LM-cut / h^max from :mod:`heuristics`
and :mod:`astar`, or Fast Downward on PDDL from :mod:`pddl_writer`), and
turn them into a posterior (:mod:`posterior`).  :mod:`dataset` scores a
folder of benchmark problems; :mod:`command` is the CLI subcommand.
"""
