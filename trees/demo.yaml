# A small demo of the tree language using only the generic leaves of behaviours/common.py:
# params, an imported subtree used twice with different port wiring, a decorator and a
# parallel. It needs no simulator: `vinum validate demo`, `vinum show demo`.
name: demo
description: Set a state, wait on the mission clock, check the state, twice.
imports:
  - subtrees/demo_parts.yaml
params:
  wait: 0.5
  target: ready
tree:
  sequence:
    name: Demo
    memory: true
    children:
      - SetValue: {name: Prepare, ports: {value: "${target}", output: "{state}"}}
      - subtree: {id: pause_then_check, name: FirstStop, ports: {seconds: "${wait}", state: "{state}", expected: "${target}"}}
      - retry:
          name: Patient
          num_failures: 2
          child:
            subtree: {id: pause_then_check, name: SecondStop, ports: {state: "{state}", expected: ready}}
      - parallel:
          name: Finish
          policy: success_on_all
          children:
            - Wait: {name: Settle, ports: {duration: 0.2}}
            - Succeed: {name: Report}
