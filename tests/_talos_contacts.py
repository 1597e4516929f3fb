"""Talos with both soles as hard constraints, the CoM, a hand and a posture: the stack the
contact-projection tests step (tests/test_contact_projection.py, test_projection_compiled.py)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pinocchio as pin

import taskqp as tq

DT = 0.01
SOLES = ("left_sole_link", "right_sole_link")
HAND = "gripper_left_base_link"


@dataclass
class TalosContacts:
    cfg: tq.Configuration
    solver: tq.Solver
    hand: tq.FrameTask
    home: pin.SE3  # the hand's pose at the start
    soles: list[tq.FrameTask]
    com: tq.ComTask


def talos_contacts(
    talos: tq.Robot,
    gain: float,
    com_hard: bool = False,
    limits: Any = None,
    extra: tuple = (),
    **options: Any,
) -> TalosContacts:
    """Soles hard (and the CoM, with ``com_hard``; else the CoM is the top level), then the
    hand (position only, ``gain``; its target is left to the caller), then a posture.
    ``extra``: more hard constraints; ``options``: the Solver's."""
    cfg = tq.Configuration(talos)
    soles = [tq.FrameTask(f, name=f) for f in SOLES]
    for sole in soles:
        sole.set_target_from_configuration(cfg)
    com = tq.ComTask(name="com")
    com.set_target_from_configuration(cfg)
    hand = tq.FrameTask(HAND, position_cost=1.0, orientation_cost=0.0, gain=gain)
    home = cfg.get_transform_frame_to_world(HAND)
    levels = [[hand], [tq.PostureTask(cost=0.05, gain=0.1)]]
    if not com_hard:
        levels.insert(0, [com])
    solver = tq.Solver(
        levels,
        constraints=[*soles, com, *extra] if com_hard else [*soles, *extra],
        limits=[tq.ConfigurationLimit(), tq.VelocityLimit()] if limits is None else limits,
        **options,
    )
    return TalosContacts(cfg, solver, hand, home, soles, com)
