# Velodyne LIDAR scan packets (velodyne_msgs, the ROS Velodyne drivers' message).
std_msgs/Header header     # standard ROS message header
VelodynePacket[] packets   # vector of raw packets
