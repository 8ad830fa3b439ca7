# A small real demonstration tree: scripted leaves under Parallel, Switch, Fallback, Timeout, Retry, Delay
# and a subtree, ticked at 20 Hz on the simulated clock. The quick placement times out, the careful one
# needs a second grasp attempt. It finishes SUCCESS after about 2 s of sim time (well under a second of
# wall time). `make run` runs it until the assembly mission exists.
mission: demo
description: Scripted stand-ins for perceive / plan / place, with a flaky step that is retried.
rate_hz: 20
clock: sim
timeout_s: 30
blackboard:
  mode: assemble

subtrees:
  PickAndPlace:
    Sequence:
      children:
        - Scripted: {name: plan_grasp, statuses: [RUNNING, SUCCESS]}
        - Retry:
            num_attempts: 3
            child:
              Scripted: {name: grasp, statuses: [RUNNING, FAILURE, RUNNING, SUCCESS]}
        - Timeout:
            seconds: 2.0
            child:
              Scripted: {name: place, statuses: [RUNNING, RUNNING, RUNNING, SUCCESS]}

tree:
  Sequence:
    name: demo
    children:
      - Parallel:
          name: look
          success_count: -1
          children:
            - Scripted: {name: perceive, statuses: [RUNNING, RUNNING, SUCCESS]}
            - Delay:
                seconds: 0.5
                child: {Scripted: {name: settle, statuses: [SUCCESS]}}
      - Switch:
          name: by_mode
          cases: [assemble]
          remap: {variable: mode}
          children:
            - Fallback:
                name: place_piece
                children:
                  - Timeout:
                      seconds: 0.3
                      child: {Scripted: {name: quick_place, statuses: [RUNNING]}}
                  - PickAndPlace: {name: careful_place}
            - AlwaysFailure
      - Delay:
          seconds: 1.0
          child:
            Scripted: {name: verify, statuses: [RUNNING, SUCCESS]}
