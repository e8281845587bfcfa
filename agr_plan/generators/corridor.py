"""The corridor domain of Amato & Baisero (Experiments, "Corridor Domain").

Positions ``-n..n`` (objects ``m10 .. m1 p0 p1 .. p10`` for n = 10), a door
at every position, the target starting at 0 and walking to its goal door,
waiting there while it is closed and passing when it is opened.  The
observer's own task is a stateless bandit: ``idle`` (0), ``work`` (+10),
``observe`` (-2, senses the target's position), ``open-door ?p`` (-100, opens
door p if the target is in front of it).  Goal reward +200 when the target
passes its door, so a correct opening nets +100 and a wrong one -100.
"""

from __future__ import annotations

from agr_plan.errors import OptionError

#: the largest corridor ``generate corridor`` writes (2 * size + 1 doors)
MAX_SIZE = 10_000


def check_corridor_size(n: int) -> None:
    """Raise :class:`OptionError` unless ``n`` is an integer in [0, MAX_SIZE]."""
    if not isinstance(n, int) or isinstance(n, bool) or not 0 <= n <= MAX_SIZE:
        raise OptionError(f"must be an integer from 0 to {MAX_SIZE}, got {n!r}", parameter="size")


def position_name(i: int) -> str:
    return f"p{i}" if i >= 0 else f"m{-i}"


def corridor_files(n: int = 10) -> dict[str, str]:
    """The three input files (domain.pddl, observer.pddl, goals.txt) of a
    corridor with positions ``-n..n`` (2n+1 goals)."""
    if n < 0:
        raise ValueError("corridor size must be >= 0")
    positions = [position_name(i) for i in range(-n, n + 1)]
    adj = " ".join(
        f"(adj {positions[i]} {positions[i + 1]}) (adj {positions[i + 1]} {positions[i]})"
        for i in range(len(positions) - 1))
    domain = f"""; Corridor domain (Amato & Baisero, Active Goal Recognition), size n = {n}.
; The target walks to its goal door and passes it once the observer opens it.
(define (domain corridor-target)
  (:requirements :strips :typing)
  (:types pos)
  (:predicates (at ?p - pos) (adj ?p ?q - pos) (open ?p - pos) (passed ?p - pos))

  (:action move
    :parameters (?from ?to - pos)
    :precondition (and (at ?from) (adj ?from ?to))
    :effect (and (not (at ?from)) (at ?to)))

  ; (open ?p) is changed only by the observer: the target waits at a closed door.
  (:action pass
    :parameters (?p - pos)
    :precondition (and (at ?p) (open ?p))
    :effect (and (not (at ?p)) (passed ?p))))

(define (problem corridor-target-start)
  (:domain corridor-target)
  (:objects {' '.join(positions)} - pos)
  (:init (at p0)
    {adj}))
"""
    observer = """; The observer of the corridor: a stateless bandit plus remote doors.
(define (domain corridor-observer)
  (:requirements :strips :typing :conditional-effects :contingent)
  (:types pos)
  (:predicates (at ?p - pos) (open ?p - pos))
  (:functions (reward) (goal-reward))

  (:action idle
    :parameters ())

  (:action work
    :parameters ()
    :effect (increase (reward) 10))

  ; Explicit sensing (A_O): learn where the target is.
  (:action observe
    :parameters ()
    :effect (decrease (reward) 2)
    :observe (forall (?p - pos) (at ?p)))

  ; Decision action (A_D): the door opens only if the target stands at it.
  (:action open-door
    :parameters (?p - pos)
    :effect (and (when (at ?p) (open ?p))
                 (decrease (reward) 100))))

(define (problem corridor-observer-task)
  (:domain corridor-observer)
  (:init (= (goal-reward) 200))
  (:metric maximize (reward)))
"""
    goals = "; one candidate goal door per line\n" + "".join(f"(passed {p})\n" for p in positions)
    return {"domain.pddl": domain, "observer.pddl": observer, "goals.txt": goals}
