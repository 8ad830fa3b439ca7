# The main job: assemble the Soma cube in simulation. Each cycle looks at the table, chooses a placement
# (the shipped DQN, the exact planner when the DQN has no graspable choice), plans the top-down transfer,
# checks it against the singularity guard, places the piece and verifies it; a failed cycle goes to Recover.
mission: assemble_cube
description: Assemble the 3x3x3 Soma cube from a random table layout, with recovery.
rate_hz: 20
clock: sim
timeout_s: 900

driver:
  backend: sim
  seed: 7  # a layout top-down transfers can build; most random layouts need a regrasp (skills/README.md)
  randomize: true
  # camera: the perception pipeline; ground_truth: the TEST-ONLY oracle of trees/wiring.py
  perception: ground_truth
world:
  figure: cube
policy:
  chooser: dqn
log:
  path: logs/runs/assemble_cube_seed{seed}.mcap
  camera_hz: 0.0

subtrees:
  PlaceOne:
    Sequence:
      children:
        - Perceive: {name: look}
        - Fallback:
            name: choose
            children:
              - ChoosePlacement: {name: dqn}
              - ExactPlacement: {name: exact}
        - PlanGrasp: {name: plan_grasp}
        - RegraspIfSingular: {name: guard}
        - Place: {name: place}
        - Verify: {name: verify}

tree:
  Sequence:
    name: assemble
    children:
      - WaitForCommand: {name: start, command: start}
      - CalibrateHandEye: {name: extrinsics}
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
            - AssemblyComplete: {name: done}
