"""`aop verify`: explore the schedules of an agent system and check properties on every run.

control.py      choice points as decisions; schedule files (the kernel's and interpreter's hooks)
reduction.py    the partial-order reduction: which ready processes' orders need not be permuted
statehash.py    a canonical encoding of the whole system state, for pruning revisited states
properties.py   the properties file (properties.lark) and its located diagnostics
monitor.py      checks the properties on a run, event by event
explore.py      the depth-first search over schedules by stateless re-execution
docs/verification.md says what is checked and why the reductions are sound.
"""
