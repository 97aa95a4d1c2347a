# One closed configuration of the truss: node positions and the member lengths that go with them.
# Node order is geotruss_core.truss.geometry.NODE_NAMES (FL FR FT ML MR MB RL RR RT);
# member order is geotruss_core.truss.geometry.MEMBERS (21 node-index pairs).
geometry_msgs/Point[9] nodes   # node centre positions in the world frame [m]
float64[21] lengths            # member pin-to-pin (node-centre to node-centre) lengths [m]
