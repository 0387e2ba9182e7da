"""Export of recordings: ROS 1 and ROS 2 bags, Rerun."""
