


(define (problem briefcase-o14)
(:domain briefcase)
(:objects l0 l1 l2 l3 l4 l5 l6 l7 l8 l9 l10 l11 l12 l13 l14 - location
          o0 o1 o2 o3 o4 o5 o6 o7 o8 o9 o10 o11 o12 o13 - portable)
(:init
(at o0 l12)
(at o1 l9)
(at o2 l14)
(at o3 l1)
(at o4 l5)
(at o5 l3)
(at o6 l11)
(at o7 l7)
(at o8 l0)
(at o9 l13)
(at o10 l5)
(at o11 l1)
(at o12 l1)
(at o13 l6)
(is-at l7)
)
(:goal
(and
(at o0 l10)
(at o1 l0)
(at o2 l13)
(at o3 l11)
(at o4 l5)
(at o5 l6)
(at o6 l14)
(at o7 l8)
(at o8 l3)
(at o9 l14)
(at o10 l4)
(at o11 l4)
(at o12 l1)
(at o13 l12)
(is-at l5)
)
)
)


