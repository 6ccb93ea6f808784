"""The physical side: every part the firmware acts on or senses.

H-bridge -> DC motor -> gearbox -> pulley -> string -> sheet [-> food], and back through the
encoder and the current sense. :class:`~.plant.Plant` steps them once per cycle.
"""
from .current_sense import CurrentSense
from .encoder import Encoder
from .food import BULK_FOODS, FOODS, BulkFood, FoodItem
from .gearbox import Gearbox
from .hbridge import HBridge
from .motor import DCMotor
from .plant import FIDELITIES, Fidelity, Plant, PlantState, SensorReadings
from .pulley import Pulley
from .sheet_load import SheetLoad
from .string import String

__all__ = ["BULK_FOODS", "BulkFood", "CurrentSense", "DCMotor", "Encoder", "FIDELITIES", "FOODS", "Fidelity", "FoodItem", "Gearbox",
           "HBridge", "Plant", "PlantState", "Pulley", "SheetLoad", "String"]
