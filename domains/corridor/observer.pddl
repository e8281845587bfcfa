; The observer of the corridor: a stateless bandit plus remote doors.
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
