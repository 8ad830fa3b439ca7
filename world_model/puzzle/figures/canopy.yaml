name: canopy
description: the bathtub upside down; its roof overhangs the hollow, so it has solutions but cannot be built from above
layers:
  - |
    #####
    #...#
    #####
  - |
    #####
    #####
    #####
