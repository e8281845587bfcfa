; The target of the kitchen: a cook who brings the two ingredients of one
; recipe (its hidden goal) from their stores to the counter, one at a time.
; The shelf is always open; the fridge, the pantry and the cellar are locked
; until the observer unlocks them ((open ?p) is a fluent only the observer
; adds: a cook at a locked store waits there).
(define (domain kitchen-target)
  (:requirements :strips :typing :negative-preconditions)
  (:types place ingredient)
  (:predicates (at ?p - place) (link ?a ?b - place) (stored ?i - ingredient ?p - place)
               (holding ?i - ingredient) (handfree) (on-counter ?i - ingredient)
               (counter ?p - place) (open ?p - place))

  (:action move
    :parameters (?a ?b - place)
    :precondition (and (at ?a) (link ?a ?b))
    :effect (and (not (at ?a)) (at ?b)))

  (:action take
    :parameters (?i - ingredient ?p - place)
    :precondition (and (at ?p) (stored ?i ?p) (open ?p) (handfree) (not (on-counter ?i)))
    :effect (and (holding ?i) (not (handfree))))

  (:action put
    :parameters (?i - ingredient ?p - place)
    :precondition (and (at ?p) (counter ?p) (holding ?i))
    :effect (and (not (holding ?i)) (handfree) (on-counter ?i))))

(define (problem kitchen-start)
  (:domain kitchen-target)
  (:objects counter shelf fridge pantry cellar - place
            water veg eggs flour - ingredient)
  (:init (at counter) (handfree) (counter counter)
         (link counter shelf) (link shelf counter) (link counter fridge) (link fridge counter)
         (link counter pantry) (link pantry counter) (link counter cellar) (link cellar counter)
         (stored water shelf) (stored veg cellar) (stored eggs fridge) (stored flour pantry)
         (open shelf)))
