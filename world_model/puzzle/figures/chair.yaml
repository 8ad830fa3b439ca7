name: chair
description: a 3 x 3 seat two cells high with a backrest three cells wide rising three more
layers:
  - |
    ###
    ###
    ###
  - |
    ###
    ###
    ###
  - |
    ...
    ...
    ###
  - |
    ...
    ...
    ###
  - |
    ...
    ...
    ###
