//! The motion toolkit: SMPL's 24-joint tree, rotations, forward kinematics, clips and their
//! playback, the bodies, self-contact, and the motion files (BVH, npz).

pub mod body;
pub mod clip;
pub mod contact;
pub mod demo;
pub mod formats;
pub mod kinematics;
pub mod playback;
pub mod rotation;
pub mod skeleton;
