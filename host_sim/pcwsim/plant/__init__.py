"""Plant model: the robot's rigid bodies with slipping wheel-ground contacts, and its drives.

    from pcwsim.plant import Plant, PlantParams, Drives
    plant = Plant(PlantParams(mu=0.2), dt=2e-4)
    plant.reset(pose=(0, 0, 0), phi=(0, 0, 0, 0))
    plant.step(gamma)            # 8 torques, [rho_1, phi_1, ..., rho_4, phi_4]
    plant.truth()                # ground truth: pose, twist, slip, contact forces, ...

The CAN side of the drives is ``pcwsim.plant.drives_can.DrivesCan`` (imported on its own so the
physics has no CAN dependency). README.md in this folder documents the model.
"""

from .drives import Drives
from .params import PlantParams
from .plant import Plant

__all__ = ["Drives", "Plant", "PlantParams"]
