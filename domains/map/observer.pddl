; The observer of map paper: walk the grid, work at a work station, help the target.
;   ..T..
;   1###2
;   .3O4.
;   ##W##
; # wall, . free cell cX_Y (column X, row Y; up is y-1), T target start,
; O observer start, W work station, 1..4 task stations s1..s4.
(define (domain map-observer)
  (:requirements :strips :typing :negative-preconditions :equality :conditional-effects
                 :disjunctive-preconditions :quantified-preconditions :contingent)
  (:types cell station)
  (:predicates
    ; shared with the target's domain: hidden, known only through sensing
    (at ?c - cell) (visited ?s - station) (offered ?c - cell) (station-at ?s - station ?c - cell)
    ; the observer's own: always known
    (obs-at ?c - cell) (work-station ?c - cell) (visible ?o ?p - cell)
    (step-left ?from ?to - cell) (step-right ?from ?to - cell)
    (step-up ?from ?to - cell) (step-down ?from ?to - cell))
  (:functions (reward) (goal-reward))

  (:action idle
    :parameters ())

  ; The observer's own task: +5 at a work station, -10 elsewhere.
  (:action work
    :parameters ()
    :effect (forall (?c - cell)
              (and (when (and (obs-at ?c) (work-station ?c)) (increase (reward) 5))
                   (when (and (obs-at ?c) (not (work-station ?c))) (decrease (reward) 10)))))

  ; (step-left ?from ?to): ?to is the free cell left of ?from; into a wall: stay.
  (:action move-left
    :parameters ()
    :effect (and (decrease (reward) 1)
                 (forall (?from ?to - cell)
                   (when (and (obs-at ?from) (step-left ?from ?to))
                         (and (not (obs-at ?from)) (obs-at ?to))))))

  ; (step-right ?from ?to): ?to is the free cell right of ?from; into a wall: stay.
  (:action move-right
    :parameters ()
    :effect (and (decrease (reward) 1)
                 (forall (?from ?to - cell)
                   (when (and (obs-at ?from) (step-right ?from ?to))
                         (and (not (obs-at ?from)) (obs-at ?to))))))

  ; (step-up ?from ?to): ?to is the free cell above ?from; into a wall: stay.
  (:action move-up
    :parameters ()
    :effect (and (decrease (reward) 1)
                 (forall (?from ?to - cell)
                   (when (and (obs-at ?from) (step-up ?from ?to))
                         (and (not (obs-at ?from)) (obs-at ?to))))))

  ; (step-down ?from ?to): ?to is the free cell below ?from; into a wall: stay.
  (:action move-down
    :parameters ()
    :effect (and (decrease (reward) 1)
                 (forall (?from ?to - cell)
                   (when (and (obs-at ?from) (step-down ?from ?to))
                         (and (not (obs-at ?from)) (obs-at ?to))))))

  ; Decision action (A_D): help the target on the observer's cell.  The help
  ; is offered only if the target stands there, at a station, with every
  ; other station visited (its goal, all stations cleared); -100 regardless.
  (:action help
    :parameters ()
    :effect (and (decrease (reward) 100)
                 (forall (?s - station ?c - cell)
                   (when (and (obs-at ?c) (at ?c) (station-at ?s ?c)
                              (forall (?t - station) (or (= ?t ?s) (visited ?t))))
                         (offered ?c)))))

  ; Implicit sensing (line of sight): after every step, the observer learns
  ; whether the target is on each cell visible from its own.
  (:sensor see
    :parameters (?o ?p - cell)
    :condition (and (obs-at ?o) (visible ?o ?p))
    :sense (at ?p)))

(define (problem map-observer-paper)
  (:domain map-observer)
  (:objects
    c0_0 c1_0 c2_0 c3_0 c4_0 c0_1 c4_1 c0_2 c1_2 c2_2 c3_2 c4_2 c2_3 - cell
    s1 s2 s3 s4 - station)
  (:init (= (goal-reward) 200)
    (obs-at c2_2)
    (work-station c2_3)
    (step-left c1_0 c0_0) (step-left c2_0 c1_0) (step-left c3_0 c2_0) (step-left c4_0 c3_0)
    (step-left c1_2 c0_2) (step-left c2_2 c1_2) (step-left c3_2 c2_2) (step-left c4_2 c3_2)
    (step-right c0_0 c1_0) (step-right c1_0 c2_0) (step-right c2_0 c3_0) (step-right c3_0 c4_0)
    (step-right c0_2 c1_2) (step-right c1_2 c2_2) (step-right c2_2 c3_2) (step-right c3_2 c4_2)
    (step-up c0_1 c0_0) (step-up c4_1 c4_0) (step-up c0_2 c0_1) (step-up c4_2 c4_1)
    (step-up c2_3 c2_2) (step-down c0_0 c0_1) (step-down c4_0 c4_1) (step-down c0_1 c0_2)
    (step-down c4_1 c4_2) (step-down c2_2 c2_3)
    (visible c0_0 c0_0) (visible c0_0 c1_0) (visible c0_0 c2_0) (visible c0_0 c3_0)
    (visible c0_0 c4_0) (visible c0_0 c0_1) (visible c0_0 c0_2) (visible c1_0 c0_0)
    (visible c1_0 c1_0) (visible c1_0 c2_0) (visible c1_0 c3_0) (visible c1_0 c4_0)
    (visible c2_0 c0_0) (visible c2_0 c1_0) (visible c2_0 c2_0) (visible c2_0 c3_0)
    (visible c2_0 c4_0) (visible c3_0 c0_0) (visible c3_0 c1_0) (visible c3_0 c2_0)
    (visible c3_0 c3_0) (visible c3_0 c4_0) (visible c4_0 c0_0) (visible c4_0 c1_0)
    (visible c4_0 c2_0) (visible c4_0 c3_0) (visible c4_0 c4_0) (visible c4_0 c4_1)
    (visible c4_0 c4_2) (visible c0_1 c0_0) (visible c0_1 c0_1) (visible c0_1 c0_2)
    (visible c4_1 c4_0) (visible c4_1 c4_1) (visible c4_1 c4_2) (visible c0_2 c0_0)
    (visible c0_2 c0_1) (visible c0_2 c0_2) (visible c0_2 c1_2) (visible c0_2 c2_2)
    (visible c0_2 c3_2) (visible c0_2 c4_2) (visible c1_2 c0_2) (visible c1_2 c1_2)
    (visible c1_2 c2_2) (visible c1_2 c3_2) (visible c1_2 c4_2) (visible c2_2 c0_2)
    (visible c2_2 c1_2) (visible c2_2 c2_2) (visible c2_2 c3_2) (visible c2_2 c4_2)
    (visible c2_2 c2_3) (visible c3_2 c0_2) (visible c3_2 c1_2) (visible c3_2 c2_2)
    (visible c3_2 c3_2) (visible c3_2 c4_2) (visible c4_2 c4_0) (visible c4_2 c4_1)
    (visible c4_2 c0_2) (visible c4_2 c1_2) (visible c4_2 c2_2) (visible c4_2 c3_2)
    (visible c4_2 c4_2) (visible c2_3 c2_2) (visible c2_3 c2_3))
  (:metric maximize (reward)))
