"""The runner: the cycle-stepped simulator (:mod:`.simulator`), its fused default-fidelity
cycle (:mod:`.fused_cycle`), and the truth monitor that holds the board's belief to the
plant (:mod:`.truth`)."""
