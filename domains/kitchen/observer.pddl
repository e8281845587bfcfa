; The observer of the kitchen: a robot with its own chore (cleaning, +5 a
; step) that can peek at the cook (-1: where it is and what it holds) and
; unlock a store (-20, whether or not the cook needs it).  The cook's recipe
; pays +100 once all its ingredients are on the counter.
(define (domain kitchen-observer)
  (:requirements :strips :typing :contingent)
  (:types place ingredient)
  (:predicates (at ?p - place) (holding ?i - ingredient) (open ?p - place) (lockable ?p - place))
  (:functions (reward) (goal-reward))

  (:action idle
    :parameters ())

  ; the observer's own task (A_P)
  (:action clean
    :parameters ()
    :effect (increase (reward) 5))

  ; explicit sensing (A_O)
  (:action peek
    :parameters ()
    :effect (decrease (reward) 1)
    :observe (and (forall (?p - place) (at ?p)) (forall (?i - ingredient) (holding ?i))))

  ; decision action (A_D): the cook needs the store open to take from it
  (:action unlock
    :parameters (?p - place)
    :precondition (lockable ?p)
    :effect (and (open ?p) (decrease (reward) 20))))

(define (problem kitchen-task)
  (:domain kitchen-observer)
  (:objects counter shelf fridge pantry cellar - place
            water veg eggs flour - ingredient)
  (:init (= (goal-reward) 100) (lockable fridge) (lockable pantry) (lockable cellar))
  (:metric maximize (reward)))
