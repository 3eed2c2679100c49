


(define (problem briefcase-o10)
(:domain briefcase)
(:objects l0 l1 l2 l3 l4 l5 l6 l7 l8 l9 l10 - location
          o0 o1 o2 o3 o4 o5 o6 o7 o8 o9 - portable)
(:init
(at o0 l1)
(at o1 l6)
(at o2 l9)
(at o3 l8)
(at o4 l9)
(at o5 l3)
(at o6 l9)
(at o7 l1)
(at o8 l3)
(at o9 l9)
(is-at l9)
)
(:goal
(and
(at o0 l3)
(at o1 l10)
(at o2 l7)
(at o3 l8)
(at o4 l5)
(at o5 l9)
(at o6 l1)
(at o7 l6)
(at o8 l4)
(at o9 l6)
(is-at l3)
)
)
)


