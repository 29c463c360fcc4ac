"""The virtual rig's plant: frame, wires, self-locking winches, current sensors and IMUs."""
from hil.plant.model import Plant, PlantState
from hil.plant.params import PlantConfigError, PlantParams, load_plant_params

__all__ = ["Plant", "PlantState", "PlantParams", "PlantConfigError", "load_plant_params"]
