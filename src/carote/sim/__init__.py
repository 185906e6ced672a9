"""MuJoCo plants and disturbances (extra ``sim``); imported lazily by the rest of CAROTE."""

from carote.sim.render import choose_gl_platform

choose_gl_platform()  # before MuJoCo is first imported, so headless rendering finds EGL/OSMesa

from carote.sim.disturbances import DelayedChannel, LocalizationNoise  # noqa: E402
from carote.sim.plant import PlantState, YoubotPlant  # noqa: E402
from carote.sim.render import render_configurations  # noqa: E402
from carote.sim.scene import SceneObstacle, build_youbot_scene  # noqa: E402

__all__ = [
    "DelayedChannel",
    "LocalizationNoise",
    "PlantState",
    "SceneObstacle",
    "YoubotPlant",
    "build_youbot_scene",
    "choose_gl_platform",
    "render_configurations",
]
