"""GeoTrussRover primitive planner and the single ROS-free truss model (geotruss_planner.truss)."""
