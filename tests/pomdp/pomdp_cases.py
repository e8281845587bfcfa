"""Hand-written inputs shared by the POMDP tests: the tiger problem, a small
AGR domain whose observer has preconditions, and a stand-in ``pomdpsol``.

Nothing here calls the code under test."""

from __future__ import annotations

import stat
import sys
from pathlib import Path

# The tiger problem (Kaelbling, Littman & Cassandra 1998), written from its
# definition, using every shortcut of the format: identity and uniform
# matrices, a uniform row with a wildcard, a numeric matrix, entries with
# wildcards, and a reward overridden by a later, more specific line.
TIGER = """\
# the tiger problem
discount: 0.95
values: reward
states: tiger-left tiger-right
actions: listen open-left open-right
observations: hear-left hear-right   # what listening tells

start: uniform

T: listen
identity
T: open-left
uniform
T: open-right : * uniform

O: listen
0.85 0.15
0.15 0.85
O: open-left uniform
O: open-right : * : * 0.5

R: listen : * : * : * -1
R: open-left : tiger-left : * : * -100
R: open-left : tiger-right : * : * 10
R: open-right : * : * : * 10
R: open-right : tiger-right : * : * -100
"""

# The same problem with every entry spelled out, by index where possible.
TIGER_EXPLICIT = """\
discount: 0.95
values: cost
states: tiger-left tiger-right
actions: listen open-left open-right
observations: 2
start: 0.5 0.5
T: 0 : 0 : 0 1.0
T: 0 : 1 : 1 1.0
T: 1 : 0 : 0 0.5
T: 1 : 0 : 1 0.5
T: 1 : 1 : 0 0.5
T: 1 : 1 : 1 0.5
T: 2 : 0
0.5 0.5
T: 2 : 1
0.5 0.5
O: 0 : 0 : 0 0.85
O: 0 : 0 : 1 0.15
O: 0 : 1 : 0 0.15
O: 0 : 1 : 1 0.85
O: 1 : 0
0.5 0.5
O: 1 : 1
0.5 0.5
O: 2
0.5 0.5 0.5 0.5
R: listen : tiger-left : tiger-left : 0 1.0
R: listen : tiger-left : tiger-left : 1 1.0
R: listen : tiger-right
1.0 1.0
1.0 1.0
R: open-left : tiger-left : tiger-left
100 100
R: open-left : tiger-left : tiger-right
100 100
R: open-left : tiger-right : * : * -10
R: open-right : tiger-left : * : * -10
R: open-right : tiger-right : * : * 100.0
"""

# A small AGR problem whose observer actions have preconditions over its own
# atom (ready): look needs it, prepare needs its absence.  The target walks
# start -> mid -> left or right (its goal); betting right pays 20.
GATED_DOMAIN = """\
(define (domain fork)
  (:requirements :strips :typing)
  (:types pos)
  (:predicates (at ?p - pos) (link ?p ?q - pos))
  (:action move
    :parameters (?from ?to - pos)
    :precondition (and (at ?from) (link ?from ?to))
    :effect (and (not (at ?from)) (at ?to))))
(define (problem fork-start)
  (:domain fork)
  (:objects start mid left right - pos)
  (:init (at start) (link start mid) (link mid left) (link mid right)))
"""
GATED_OBSERVER = """\
(define (domain gated-observer)
  (:requirements :strips :typing :contingent)
  (:types pos)
  (:constants left right - pos)
  (:predicates (at ?p - pos) (ready))
  (:functions (reward) (goal-reward))
  (:action idle :parameters ())
  (:action prepare :parameters () :precondition (not (ready)) :effect (and (ready) (decrease (reward) 1)))
  (:action look :parameters () :precondition (ready)
    :effect (and (not (ready)) (decrease (reward) 1))
    :observe (forall (?p - pos) (at ?p)))
  (:action bet-left :parameters () :effect (when (at left) (increase (reward) 20)))
  (:action bet-right :parameters () :effect (when (at right) (increase (reward) 20))))
(define (problem gated-task)
  (:domain gated-observer)
  (:init (= (goal-reward) 0)))
"""
GATED_GOALS = "(at left)\n(at right)\n"
GATED = {"domain.pddl": GATED_DOMAIN, "observer.pddl": GATED_OBSERVER, "goals.txt": GATED_GOALS}

# What pomdpsol prints (the layout of SARSOP 0.96's output).
SARSOP_STDOUT = """
Loading the model ...
  input file   : model.pomdp
  loading time : 0.03s 

SARSOP initializing ...
  initialization time : 0.00s

-------------------------------------------------------------------------------
 Time   |#Trial |#Backup |LBound    |UBound    |Precision  |#Alphas |#Beliefs  
-------------------------------------------------------------------------------
 0       0       0        157.072    226.707    69.6343     24       1        
 0.04    1       50       157.072    214.492    57.42       24       33       
 0.25    37      1087     204.805    204.806    0.00098     245      327      
-------------------------------------------------------------------------------

SARSOP finishing ...
  target precision reached
  target precision  : 0.001000
  precision reached : 0.000980 

-------------------------------------------------------------------------------
 Time   |#Trial |#Backup |LBound    |UBound    |Precision  |#Alphas |#Beliefs  
-------------------------------------------------------------------------------
 0.25    37      1087     204.805    204.806    0.00098     245      327      
-------------------------------------------------------------------------------

Writing out policy ...
  output file : model.policy

"""

_FAKE = '''\
#!{python}
"""A stand-in for pomdpsol: prints SARSOP's table and writes a policy of one
zero vector (one action) over the model's states."""
import re, sys
args = sys.argv[1:]
model = args[0]
out = args[args.index("--output") + 1]
text = open(model).read()
if model.endswith(".pomdpx"):
    n = len(re.search(r"<StateVar.*?<ValueEnum>(.*?)</ValueEnum>", text, re.S).group(1).split())
else:
    n = len(re.search(r"^states:(.*?)^actions:", text, re.S | re.M).group(1).split())
with open(out, "w") as f:
    f.write('<?xml version="1.0" encoding="ISO-8859-1"?>\\n<Policy version="0.1" type="value" model="m">\\n')
    f.write('<AlphaVector vectorLength="%d" numObsValue="1" numVectors="1">\\n' % n)
    f.write('<Vector action="{action}" obsValue="0">' + "0 " * n + '</Vector>\\n</AlphaVector> </Policy>\\n')
with open(out + ".args", "w") as f:
    f.write(" ".join(args))
sys.stdout.write({stdout!r})
'''


def fake_pomdpsol(directory: Path, action: int = 0) -> Path:
    """An executable stand-in for ``pomdpsol`` in ``directory`` whose policy
    always takes the export's action ``action``; it records its arguments
    next to the policy file (``<policy>.args``)."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "pomdpsol"
    path.write_text(_FAKE.format(python=sys.executable, stdout=SARSOP_STDOUT, action=action))
    path.chmod(path.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return path
