# The assembly tree every assembly mission shares (included, not run on its own). Each cycle looks at the
# table, chooses a placement (the shipped DQN on the cube; the exact constrained planner when the DQN has no
# graspable choice or the figure is not the cube), plans the next transfer (the top-down insertion, or when the
# piece's rest cannot reach the placement, a flip onto the regrasp stand), checks it against the singularity
# guard, executes it and verifies an inserted piece (a flip ends the cycle: the next one looks again and picks
# the piece from the stand); a failed cycle goes to Recover, which gives up when its budget is spent. A cycle
# after a failure that may have moved placed pieces (a slip, an arm stopped mid-motion) first verifies the
# assembly, so a knocked piece is taken out instead of built on.
description: Shared assembly subtrees.
subtrees:
  Calibrate:  # a motion fault during calibration is recovered (wait out a stop, ...), then calibration restarts
    Retry:
      name: calibration
      num_attempts: 3
      child:
        Fallback:
          children:
            - CalibrateHandEye: {name: extrinsics, mode: calibrate}
            - ForceFailure: {child: {Recover: {name: recover_calibration}}}
  PlaceOne:
    Sequence:
      children:
        - Fallback:  # after a slip or an arm stopped mid-motion, check the built part before building on it
            name: recheck
            children:
              - Inverter: {child: AssemblyMayBeDisturbed}
              - Verify: {name: recheck_assembly}
        - Perceive: {name: look}
        - Fallback:
            name: choose
            children:
              - ChoosePlacement: {name: dqn}
              - ExactPlacement: {name: exact}
        - PlanGrasp: {name: plan_grasp}
        - RegraspIfSingular: {name: guard}
        - Place: {name: place}
        - Fallback:
            name: check
            children:
              - LastTransferWasFlip: {name: flipped}
              - Verify: {name: verify}
  Assemble:
    Sequence:
      children:
        - WaitForCommand: {name: start, command: start}
        - Calibrate: {name: calibrate, autoremap: true}  # hand-eye on the table's chessboard first
        - Fallback:
            name: build
            children:
              - Repeat:
                  num_cycles: -1
                  child:
                    Sequence:
                      name: cycle
                      children:
                        - Inverter: {child: AssemblyComplete}
                        - Fallback:
                            name: attempt
                            children:
                              - PlaceOne: {name: place_one, autoremap: true}
                              - Recover: {name: recover}
              - Sequence:  # done: every cell booked, and no placed piece reported off since it was placed
                  name: done
                  children:
                    - AssemblyComplete: {name: complete}
                    - NoPieceFoundOff: {name: none_off}
