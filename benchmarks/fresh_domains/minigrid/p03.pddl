(define (problem grid_2Hroom2_fpl_s0_seed1_n0)
  (:domain grid)
  (:objects
    p0 p1 p2 p3 p4 p5 p6 p7 p8
    shape0
    key0
  )
  (:init
    ; Object types
    (place p0) (place p1) (place p2) (place p3) (place p4) (place p5) (place p6) (place p7) (place p8)
    (shape shape0)
    (key key0)
    ; Open/locked cells
    (open p0) (open p1) (open p2) (open p3) (open p4) (open p5) (open p7) (open p8)
    (locked p6)
    ; Connected cells
    (conn p0 p1)
    (conn p0 p4)
    (conn p1 p0)
    (conn p1 p5)
    (conn p2 p3)
    (conn p2 p7)
    (conn p3 p2)
    (conn p3 p8)
    (conn p4 p0)
    (conn p4 p5)
    (conn p5 p4)
    (conn p5 p1)
    (conn p5 p6)
    (conn p6 p5)
    (conn p6 p7)
    (conn p7 p6)
    (conn p7 p2)
    (conn p7 p8)
    (conn p8 p7)
    (conn p8 p3)
    ; Lock and key shapes
    (lock-shape p6 shape0)
    (key-shape key0 shape0)
    ; Key placement
    (at key0 p7)
    ; Robot placement
    (at-robot p3)
    (arm-empty)
  )
  (:goal (at-robot p0))
)
