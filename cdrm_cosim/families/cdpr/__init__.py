"""The generic CDPR family's controller side (``docs/families/cdpr.md``): the model
(:mod:`~cdrm_cosim.families.cdpr.model`, any rigid platform pulled by n cables from its robot
file), the task-space PD with gravity compensation ``cdpr_pd`` and the computed torque
``cdpr_computed_torque`` (:mod:`~cdrm_cosim.families.cdpr.control`) and the Slotine–Li
task-space adaptive ``cdpr_adaptive`` (:mod:`~cdrm_cosim.families.cdpr.adaptive`) feeding the
shared ``tension_allocator``, and the sketch. The plant side is :mod:`plant_models.families.cdpr`."""

from cdrm_cosim.families.cdpr.adaptive import CdprAdaptive
from cdrm_cosim.families.cdpr.control import CdprComputedTorque, CdprPd
from cdrm_cosim.families.cdpr.draw import draw
from cdrm_cosim.families.cdpr.model import CdprRobot
from cdrm_cosim.family import Family
from plant_models.families.cdpr import FAMILY as PLANT

FAMILY = Family(plant=PLANT, model=CdprRobot, draw=draw, blocks=(CdprPd, CdprComputedTorque, CdprAdaptive))
