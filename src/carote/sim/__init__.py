"""MuJoCo plants and disturbances (extra ``sim``); imported lazily by the rest of CAROTE."""

from carote.sim.plant import PlantState, YoubotPlant
from carote.sim.scene import SceneObstacle, build_youbot_scene

__all__ = ["PlantState", "SceneObstacle", "YoubotPlant", "build_youbot_scene"]
