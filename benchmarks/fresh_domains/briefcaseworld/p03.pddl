


(define (problem briefcase-o5)
(:domain briefcase)
(:objects l0 l1 l2 l3 l4 l5 - location
          o0 o1 o2 o3 o4 - portable)
(:init
(at o0 l0)
(at o1 l1)
(at o2 l0)
(at o3 l0)
(at o4 l3)
(is-at l4)
)
(:goal
(and
(at o0 l4)
(at o1 l0)
(at o2 l4)
(at o3 l1)
(at o4 l4)
(is-at l4)
)
)
)


