"""tether_deployer: control of a space-tether reel (physics core, ROS 2 nodes, command line)."""
