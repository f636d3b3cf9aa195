//! The gripper from URDF (OWNER: the simulation helper).
