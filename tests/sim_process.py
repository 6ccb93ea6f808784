"""Tests start ``kirispoon sim`` the way the demo does: ``with sim_process(*args) as
(target, process)``."""
from host_driver.demo import simulator_process as sim_process

__all__ = ["sim_process"]
