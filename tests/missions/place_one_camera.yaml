# Test mission: place_one.yaml on the wrist camera, calibrated first on the chessboard as the shipped missions do
# (the stored mounting alone leaves poses biased by several mm), for fault tests that depend on what the camera sees.
mission: place_one_camera
rate_hz: 20
clock: sim
timeout_s: 200
driver: {backend: sim, seed: 7, perception: camera}
world: {figure: cube}
policy: {chooser: exact}
tree:
  Sequence:
    children:
      - CalibrateHandEye: {name: extrinsics, mode: calibrate}
      - Fallback:
          name: build
          children:
          - Repeat:
              num_cycles: -1
              child:
                Sequence:
                  name: cycle
                  children:
                    - Inverter: {child: {PiecesPlaced: {at_least: 1}}}
                    - Fallback:
                        name: attempt
                        children:
                          - Sequence:
                              name: place_one
                              children:
                                - Perceive: {name: look}
                                - ExactPlacement: {name: exact}
                                - PlanGrasp: {name: plan_grasp}
                                - RegraspIfSingular: {name: guard}
                                - Place: {name: place}
                                - Fallback:
                                    name: check
                                    children:
                                      - LastTransferWasFlip: {name: flipped}
                                      - Verify: {name: verify}
                          - Recover: {name: recover}
          - PiecesPlaced: {name: done, at_least: 1}
