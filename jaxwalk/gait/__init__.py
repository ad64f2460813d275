"""Gait pattern generator (thesis Ch. 3, ROBOTIS_STACK §2 and §4).

Host-side pieces (plans, preview gains) use NumPy; :func:`generate` needs JAX and imports it
lazily, so ``import jaxwalk.gait`` does not import JAX.
"""

from jaxwalk.gait.feedforward import balance_offset_feedforward, hip_roll_feedforward
from jaxwalk.gait.footsteps import (
    FootstepPlan,
    PlanLimits,
    StepTiming,
    auto_step_time,
    check_plan,
    level_profile,
    pad_plan,
    plan_ticks,
    plateau,
    slope,
    stack_plans,
    stairs,
    stand,
    step_timing,
    straight_walk,
    turn,
    validate_plan,
    walk_in_place,
)
from jaxwalk.gait.generator import GaitConfig, generate, to_robot_frame
from jaxwalk.gait.swing import SwingConfig, SwingParams, plan_swing
from jaxwalk.gait.zmp_preview import PreviewGains, preview_gains, preview_init, preview_scan, preview_step

__all__ = [
    "FootstepPlan", "PlanLimits", "StepTiming", "auto_step_time", "check_plan", "level_profile", "pad_plan",
    "plan_ticks", "plateau", "slope", "stack_plans", "stairs", "stand", "step_timing", "straight_walk", "turn",
    "validate_plan", "walk_in_place", "GaitConfig", "generate", "to_robot_frame", "SwingConfig", "SwingParams",
    "plan_swing", "PreviewGains", "preview_gains", "preview_init", "preview_scan", "preview_step",
    "hip_roll_feedforward", "balance_offset_feedforward",
]
