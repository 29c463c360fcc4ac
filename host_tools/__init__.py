"""Host planner: rig configuration, kinematics, pose estimation, trajectory, tension
distribution and motion control for the wire-hung wall robot (docs/planner.md)."""
from .config import DEFAULT_RIG, RigConfig, RigConfigError, load_rig_config
from .controller import Batch, MotionController
from .estimation import (DegenerateGeometryError, PoseEstimate, PoseFix, PoseKalmanFilter,
                         least_squares_pose, two_wire_intersection, wire_plane_angles)
from .planner import InfeasibleMoveError, plan_move

__all__ = ["DEFAULT_RIG", "RigConfig", "RigConfigError", "load_rig_config", "Batch",
           "MotionController", "DegenerateGeometryError", "PoseEstimate", "PoseFix",
           "PoseKalmanFilter", "least_squares_pose", "two_wire_intersection", "wire_plane_angles",
           "InfeasibleMoveError", "plan_move"]
