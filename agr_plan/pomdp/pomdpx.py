"""Writer of the ``.pomdpx`` format (SARSOP's XML format; spec:
``doc/POMDPX/PomdpxFileFormat-v1.0.pdf`` and ``pomdpx.xsd`` of SARSOP).

The model is written flat, as in the ``.pomdp`` export: one state variable
``state`` (``state_0`` before the step, ``state_1`` after, not fully
observable), one observation variable ``obs``, one action variable
``action`` and one reward variable ``reward``; every table is a ``TBL`` of
explicit entries in index order::

    <Entry><Instance>a s s'</Instance><ProbTable>p</ProbTable></Entry>

The reward function has the parents ``action state_0``: one entry per
``(a, s)`` whose expected immediate reward ``R(a, s) = sum_s' T(s, a, s')
R(s, a, s')`` (``FlatArrays.reward``, as in the ``.pomdp`` export) is not
zero.  The AGR goal reward can depend on the next state, but values only
depend on ``R(a, s)``; and SARSOP's POMDPX loader allocates one table row
per combination of parent values, so the parents ``action state_0
state_1`` -- which the writer used to give when a reward depends on the
next state -- need ``#actions * #states**2`` rows, more than SARSOP could
allocate for the time-indexed Boltzmann corridor (README, "POMDP export").
No ``*`` instances either: SARSOP expands them over every value.
Byte-identical across runs and hash seeds, like the ``.pomdp`` writer.
"""

from __future__ import annotations

from pathlib import Path
from typing import IO, Callable, Iterator

import numpy as np

from agr_plan.pomdp.cassandra import check_names, format_number, wrap
from agr_plan.pomdp.flat import FlatPomdp, IndexMaps, write_lines

STATE, STATE_PREV, STATE_NEXT = "state", "state_0", "state_1"
OBS, ACTION, REWARD = "obs", "action", "reward"


def _xml_text(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def pomdpx_lines(pomdp: FlatPomdp) -> Iterator[str]:
    """The lines of the ``.pomdpx`` text of a checked model."""
    S, A, O = pomdp.states, pomdp.actions, pomdp.observations
    yield '<?xml version="1.0" encoding="ISO-8859-1"?>'
    yield ('<pomdpx version="0.1" id="agr-plan" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
           'xsi:noNamespaceSchemaLocation="pomdpx.xsd">')
    description = " | ".join(pomdp.comments) or "exported by agr-plan"
    yield f"<Description>{_xml_text(description)}</Description>"
    yield f"<Discount>{format_number(pomdp.discount)}</Discount>"
    yield "<Variable>"
    yield f'<StateVar vnamePrev="{STATE_PREV}" vnameCurr="{STATE_NEXT}" fullyObs="false">'
    yield from _enum(S)
    yield "</StateVar>"
    yield f'<ObsVar vname="{OBS}">'
    yield from _enum(O)
    yield "</ObsVar>"
    yield f'<ActionVar vname="{ACTION}">'
    yield from _enum(A)
    yield "</ActionVar>"
    yield f'<RewardVar vname="{REWARD}"/>'
    yield "</Variable>"
    dense = ["0.0"] * len(S)
    for s, p in pomdp.start:
        dense[s] = format_number(p)
    yield "<InitialStateBelief>"
    yield f'<CondProb><Var>{STATE_PREV}</Var><Parent>null</Parent><Parameter type="TBL">'
    yield "<Entry><Instance>-</Instance><ProbTable>"
    yield from wrap(dense, "")
    yield "</ProbTable></Entry>"
    yield "</Parameter></CondProb>"
    yield "</InitialStateBelief>"
    yield "<StateTransitionFunction>"
    yield (f'<CondProb><Var>{STATE_NEXT}</Var><Parent>{ACTION} {STATE_PREV}</Parent>'
           '<Parameter type="TBL">')
    for a, rows in enumerate(pomdp.transitions):
        for s, row in enumerate(rows):
            for s2, p, _ in row:
                if p > 0.0:
                    yield (f"<Entry><Instance>{A[a]} {S[s]} {S[s2]}</Instance>"
                           f"<ProbTable>{format_number(p)}</ProbTable></Entry>")
    yield "</Parameter></CondProb>"
    yield "</StateTransitionFunction>"
    yield "<ObsFunction>"
    yield f'<CondProb><Var>{OBS}</Var><Parent>{ACTION} {STATE_NEXT}</Parent><Parameter type="TBL">'
    for a, rows in enumerate(pomdp.emissions):
        for s2, row in enumerate(rows):
            for o, p in row:
                if p > 0.0:
                    yield (f"<Entry><Instance>{A[a]} {S[s2]} {O[o]}</Instance>"
                           f"<ProbTable>{format_number(p)}</ProbTable></Entry>")
    yield "</Parameter></CondProb>"
    yield "</ObsFunction>"
    yield "<RewardFunction>"
    parents = f"{ACTION} {STATE_PREV}"
    yield f'<Func><Var>{REWARD}</Var><Parent>{parents}</Parent><Parameter type="TBL">'
    reward = pomdp.arrays().reward
    any_reward = False
    for a, s in zip(*(i.tolist() for i in np.nonzero(reward))):  # row-major: by action, then state
        any_reward = True
        yield (f"<Entry><Instance>{A[a]} {S[s]}</Instance>"
               f"<ValueTable>{format_number(float(reward[a, s]))}</ValueTable></Entry>")
    if not any_reward:  # a TBL needs an entry
        yield "<Entry><Instance>* *</Instance><ValueTable>0.0</ValueTable></Entry>"
    yield "</Parameter></Func>"
    yield "</RewardFunction>"
    yield "</pomdpx>"


def _enum(names: tuple[str, ...]) -> Iterator[str]:
    lines = list(wrap(names, "<ValueEnum>"))
    lines[-1] += "</ValueEnum>"
    return iter(lines)


def write_pomdpx(pomdp: FlatPomdp, out: str | Path | IO[str],
                 check: Callable[[str], None] | None = None) -> IndexMaps:
    """Write ``pomdp`` as a ``.pomdpx`` file (a path or a text stream);
    the same checks (and stage limit ``check``) as
    :func:`~agr_plan.pomdp.cassandra.write_cassandra`.  Returns the index
    maps the file uses."""
    pomdp.check()
    check_names(pomdp)
    write_lines(pomdpx_lines(pomdp), out, "ISO-8859-1", check)
    return pomdp.index_maps()
