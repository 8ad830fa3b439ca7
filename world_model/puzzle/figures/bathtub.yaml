name: bathtub
description: a 5 x 3 tub two layers high with a 3-cell hollow in the top layer
layers:
  - |
    #####
    #####
    #####
  - |
    #####
    #...#
    #####
