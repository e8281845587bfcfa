; Map domain (Amato & Baisero, Active Goal Recognition), map paper:
; 5x4 grid, 13 free cells, 4 task stations.
;   ..T..
;   1###2
;   .3O4.
;   ##W##
; # wall, . free cell cX_Y (column X, row Y; up is y-1), T target start,
; O observer start, W work station, 1..4 task stations s1..s4.
; The target visits every task station in any order, its goal station last,
; and waits there for the observer's help.
(define (domain map-target)
  (:requirements :strips :typing :negative-preconditions :equality
                 :disjunctive-preconditions :quantified-preconditions)
  (:types cell station)
  (:predicates (at ?c - cell) (adj ?c ?d - cell) (station-at ?s - station ?c - cell)
               (visited ?s - station) (offered ?c - cell) (helped ?s - station))

  ; Walking onto a task station does its task (any order).
  (:action move
    :parameters (?from ?to - cell)
    :precondition (and (at ?from) (adj ?from ?to))
    :effect (and (not (at ?from)) (at ?to)
                 (forall (?s - station) (when (station-at ?s ?to) (visited ?s)))))

  ; The goal station, last: every other station visited and help offered on
  ; its cell.  (offered ?c) is added only by the observer: the target waits
  ; for it.  Then the target leaves the grid.
  (:action complete
    :parameters (?s - station ?c - cell)
    :precondition (and (at ?c) (station-at ?s ?c) (offered ?c)
                       (forall (?t - station) (or (= ?t ?s) (visited ?t))))
    :effect (and (not (at ?c)) (helped ?s))))

(define (problem map-target-paper)
  (:domain map-target)
  (:objects
    c0_0 c1_0 c2_0 c3_0 c4_0 c0_1 c4_1 c0_2 c1_2 c2_2 c3_2 c4_2 c2_3 - cell
    s1 s2 s3 s4 - station)
  (:init (at c2_0)
    (station-at s1 c0_1) (station-at s2 c4_1) (station-at s3 c1_2) (station-at s4 c3_2)
    (adj c0_0 c1_0) (adj c0_0 c0_1) (adj c1_0 c0_0) (adj c1_0 c2_0) (adj c2_0 c1_0)
    (adj c2_0 c3_0) (adj c3_0 c2_0) (adj c3_0 c4_0) (adj c4_0 c3_0) (adj c4_0 c4_1)
    (adj c0_1 c0_0) (adj c0_1 c0_2) (adj c4_1 c4_0) (adj c4_1 c4_2) (adj c0_2 c1_2)
    (adj c0_2 c0_1) (adj c1_2 c0_2) (adj c1_2 c2_2) (adj c2_2 c1_2) (adj c2_2 c3_2)
    (adj c2_2 c2_3) (adj c3_2 c2_2) (adj c3_2 c4_2) (adj c4_2 c3_2) (adj c4_2 c4_1)
    (adj c2_3 c2_2)))
