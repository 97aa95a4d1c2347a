# GeoTrussRover on the robot computer: ROS 2 Jazzy (official image), the packages built with colcon,
# the `robot` graph started with its ROS 2 launch file.
#
#   docker build -f docker/Dockerfile -t geotruss .          # from the repository root
#   docker run --rm -it --network host geotruss              # SocketCAN can0 must be up on the host
#
# Not built or run in this project's CI (no Docker engine there): keep it minimal.
FROM ros:jazzy

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    PIP_BREAK_SYSTEM_PACKAGES=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    OMP_NUM_THREADS=1 \
    OPENBLAS_NUM_THREADS=1 \
    MUJOCO_GL=egl

# Debian/Ubuntu packages: ROS message packages the graph uses, Python numerics, CAN tools.
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-numpy python3-scipy python3-yaml python3-matplotlib \
        python3-colcon-common-extensions \
        ros-jazzy-rmw-fastrtps-cpp ros-jazzy-std-srvs ros-jazzy-visualization-msgs \
        ros-jazzy-rosgraph-msgs \
        can-utils iproute2 libegl1 libgl1 \
    && rm -rf /var/lib/apt/lists/*

# The design card's Python dependencies that Ubuntu does not ship, with the versions pinned in
# requirements.txt. numpy stays the one ROS was built against (constraint file).
COPY docker/requirements-docker.txt /tmp/requirements-docker.txt
RUN python3 -c 'import numpy; print(f"numpy=={numpy.__version__}")' > /tmp/constraints.txt \
    && pip3 install --no-cache-dir -c /tmp/constraints.txt -r /tmp/requirements-docker.txt

# The workspace: ros2_ws/src holds relative symlinks to the packages at the repository top level.
WORKDIR /opt/geotruss
# The robot runs the packages of the `robot` graph; geotruss_sim and geotruss_experiments (MuJoCo,
# the experiment runners) stay out of the image.
COPY geotruss_msgs geotruss_msgs
COPY geotruss_core geotruss_core
COPY geotruss_rclpy geotruss_rclpy
COPY geotruss_planner geotruss_planner
COPY geotruss_control geotruss_control
COPY geotruss_hw geotruss_hw
COPY geotruss_recording geotruss_recording
COPY geotruss_bringup geotruss_bringup
COPY ros2_ws/src ros2_ws/src
RUN source /opt/ros/jazzy/setup.bash \
    && cd ros2_ws \
    && colcon build --event-handlers console_direct+ \
        --packages-up-to geotruss_bringup --cmake-args -DBUILD_TESTING=OFF \
    && rm -rf build log

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
# Widen DDS discovery explicitly with: ... geotruss discovery_range:=SUBNET
CMD ["ros2", "launch", "geotruss_bringup", "robot.launch.py"]
