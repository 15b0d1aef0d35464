# Subtree templates used by trees/demo.yaml (imported from there).
subtrees:
  pause_then_check:
    ports:                       # default port values of every instance
      seconds: 1.0
    tree:
      sequence:
        name: PauseThenCheck
        children:
          - Wait: {name: Pause, ports: {duration: "{seconds}"}}
          - CheckValue: {name: Check, ports: {value: "{state}", expected: "{expected}"}}
