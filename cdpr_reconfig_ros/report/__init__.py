"""Review reports of recorded runs (``cdpr-reconfig report``): read a rosbag2 MCAP bag without
ROS (:mod:`.bag`, :mod:`.run`), sum it up (:mod:`.steps`), draw it (:mod:`.figures`) and write
an HTML page (:mod:`.page`, :mod:`.write`). Pure library code: no rclpy."""
