"""Learning mathematics, learners and advice mechanisms: pure Python + numpy, no ROS."""
