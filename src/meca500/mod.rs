//! The Mecademic Meca500 R3 arm, layer 2: this module owns the arm's kinematics (modified DH
//! model, flange pose, geometric Jacobian, joint and speed limits, Mecademic Euler angles), the
//! twist → joint-velocity mapping of Eq. 1 ([`TwistMapper`]), the one direction-preserving
//! joint-speed clamp ([`JointSpeedLimits`]) and the `no_std` text protocol codec ([`protocol`]).
//! It uses layer 1 (`num`, `fastmath`), nalgebra and heapless. The TCP driver and the protocol
//! simulator are host-only (`crate::host::drivers::meca500`, `crate::host::meca500_sim`).
//!
//! Facts about the robot (DH table, joint limits, protocol codes) are collected in the project's
//! `docs/meca500.md` specification; each file cites what it uses.

pub mod euler;
mod joint_speed;
pub mod kinematics;
pub mod protocol;
pub mod twist;

pub use euler::{
    euler_xyz_deg_from_rotation, euler_xyz_from_rotation, gimbal_threshold, mecademic_from_pose,
    pose_from_mecademic, rotation_from_euler_xyz, rotation_from_euler_xyz_deg,
};
pub use joint_speed::{ClampedSpeeds, JointSpeedLimits};
pub use kinematics::{
    Chain, DOF, JOINT_LIMITS_DEG, JOINT_LIMITS_RAD, JOINT_SPEED_LIMITS_DEG_S,
    JOINT_SPEED_LIMITS_RAD_S, KinematicsError, MDH_R3, MdhRow, check_joints, flange_pose,
    flange_pose_and_jacobian, jacobian,
};
pub use protocol::{Command, Message, MessageParser, Payload, RobotStatus};
pub use twist::{JointVelocities, TwistMapper, TwistMapperConfig, singularity_measure};
