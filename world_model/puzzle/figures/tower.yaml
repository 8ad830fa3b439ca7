name: tower
description: a 3 x 2 tower four cells high with a 3-cell cap on top
layers:
  - |
    ###
    ###
  - |
    ###
    ###
  - |
    ###
    ###
  - |
    ###
    ###
  - |
    ###
