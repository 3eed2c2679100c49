


(define (problem briefcase-o8)
(:domain briefcase)
(:objects l0 l1 l2 l3 l4 l5 l6 l7 l8 - location
          o0 o1 o2 o3 o4 o5 o6 o7 - portable)
(:init
(at o0 l7)
(at o1 l5)
(at o2 l3)
(at o3 l0)
(at o4 l5)
(at o5 l1)
(at o6 l8)
(at o7 l6)
(is-at l4)
)
(:goal
(and
(at o0 l6)
(at o1 l4)
(at o2 l0)
(at o3 l2)
(at o4 l0)
(at o5 l0)
(at o6 l1)
(at o7 l8)
(is-at l3)
)
)
)


