; Corridor domain (Amato & Baisero, Active Goal Recognition), size n = 10.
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
  (:objects m10 m9 m8 m7 m6 m5 m4 m3 m2 m1 p0 p1 p2 p3 p4 p5 p6 p7 p8 p9 p10 - pos)
  (:init (at p0)
    (adj m10 m9) (adj m9 m10) (adj m9 m8) (adj m8 m9) (adj m8 m7) (adj m7 m8) (adj m7 m6) (adj m6 m7) (adj m6 m5) (adj m5 m6) (adj m5 m4) (adj m4 m5) (adj m4 m3) (adj m3 m4) (adj m3 m2) (adj m2 m3) (adj m2 m1) (adj m1 m2) (adj m1 p0) (adj p0 m1) (adj p0 p1) (adj p1 p0) (adj p1 p2) (adj p2 p1) (adj p2 p3) (adj p3 p2) (adj p3 p4) (adj p4 p3) (adj p4 p5) (adj p5 p4) (adj p5 p6) (adj p6 p5) (adj p6 p7) (adj p7 p6) (adj p7 p8) (adj p8 p7) (adj p8 p9) (adj p9 p8) (adj p9 p10) (adj p10 p9)))
