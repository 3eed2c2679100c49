


(define (problem fridge-s2-f3)
(:domain fridge-domain)
(:objects 
s0-0 s0-1 s1-0 s1-1 s2-0 s2-1 
- screw
c0-0 c0-1 c1-0 c1-1 c2-0 c2-1 
- compressor
f0 f1 f2 
- fridge)
(:init
(fridge-on f0)
(attached c0-0 f0)
(fridge-on f1)
(attached c1-0 f1)
(fridge-on f2)
(attached c2-0 f2)
(fits s0-0 c0-0)
(fits s0-0 c0-1)
(screwed s0-0)
(fits s0-1 c0-0)
(fits s0-1 c0-1)
(screwed s0-1)
(fits s1-0 c1-0)
(fits s1-0 c1-1)
(screwed s1-0)
(fits s1-1 c1-0)
(fits s1-1 c1-1)
(screwed s1-1)
(fits s2-0 c2-0)
(fits s2-0 c2-1)
(screwed s2-0)
(fits s2-1 c2-0)
(fits s2-1 c2-1)
(screwed s2-1)
)
(:goal
(and
(attached c0-1 f0)
(fridge-on f0)
(attached c1-1 f1)
(fridge-on f1)
(attached c2-1 f2)
(fridge-on f2)
)
)
)


