"""What ``kirispoon report`` runs: speed against error of every fast path, and reliability (the
truth sequences, the move matrix, each detector's margin and latency, lossy links, fuzz,
soaks). Each module also runs alone: ``python -m hil_stubs.reports.bench_cycle_budget``."""
