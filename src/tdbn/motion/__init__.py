"""Reading and writing motion: CMU ASF/AMC files, forward kinematics, training data, AMC/BVH export."""
