# Raw Velodyne LIDAR packet (velodyne_msgs, the ROS Velodyne drivers' message).
builtin_interfaces/Time stamp  # packet timestamp
uint8[1206] data               # packet contents
