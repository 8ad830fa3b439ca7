# Test mission: the assembly tree of assemble_cube.yaml, stopped after the first placed piece, for the fault tests.
mission: place_one
rate_hz: 20
clock: sim
timeout_s: 200
driver: {backend: sim, seed: 7, perception: ground_truth}
world: {figure: cube}
policy: {chooser: exact}
tree:
  Fallback:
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
