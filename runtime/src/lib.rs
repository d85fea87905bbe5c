//! Controller runtime: iiwa 14 robot model, kinematics, arm-angle IK, dynamics
