


(define (problem tsp-6)
(:domain tsp)
(:objects p1 p2 p3 p4 p5 p6 )
(:init
(at p1)
)
(:goal
(and
(visited p1)
(visited p2)
(visited p3)
(visited p4)
(visited p5)
(visited p6)
)
)
)


