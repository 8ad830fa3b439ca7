name: slab
description: 27 cells in one layer (9 x 3); the screw pieces and P need two layers, so it has no solution
layers:
  - |
    #########
    #########
    #########
