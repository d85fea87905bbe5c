//! Trajectory: C2 splines with transitions, time laws with contact mode, transform by the measured pose
