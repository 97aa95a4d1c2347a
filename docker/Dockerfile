# GeoTrussRover on the robot computer: ROS 2 Jazzy (official image), the dependencies installed by
# rosdep from the package.xml files, the packages built with colcon, the `robot` graph started
# with its ROS 2 launch file.
#
#   docker build -f docker/Dockerfile -t geotruss .          # from the repository root
#   docker run --rm -it --network host \
#       --cap-add=SYS_NICE --ulimit rtprio=99 \
#       -v geotruss-runs:/var/lib/geotruss/runs \
#       geotruss                                            # SocketCAN can0 must be up on the host
#
# --cap-add=SYS_NICE and --ulimit rtprio=99 let the controller take its SCHED_FIFO priority
# (controller parameter sched_priority); without them it logs that it cannot and runs at normal
# priority. Runs (rosbag2 bag directories) are written to the volume at /var/lib/geotruss/runs, so
# they outlive the container.
#
# This file is not built or run by the project's CI: the development machines and CI have no
# Docker engine. What CI checks of it: every import is declared in a package.xml or in
# docker/requirements-docker.txt (tests/architecture/test_package_dependencies.py), and the
# workspace builds with colcon (scripts/test.sh, against the pip ROS 2 wheels).
FROM ros:jazzy

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    PIP_BREAK_SYSTEM_PACKAGES=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    OMP_NUM_THREADS=1 \
    OPENBLAS_NUM_THREADS=1

# Tools of the robot computer that no package imports: CAN utilities and the network tool that
# brings can0 up.
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip can-utils iproute2 \
    && rm -rf /var/lib/apt/lists/*

# The workspace: only the packages of the `robot` graph (geotruss_sim and geotruss_experiments,
# MuJoCo and the experiment runners, stay out of the image). tf2_msgs/ stays out too: it exists
# for the pip-wheel venv, and here rosdep installs the distribution's (ros-jazzy-tf2-msgs).
WORKDIR /opt/geotruss/ros2_ws/src
COPY geotruss_msgs geotruss_msgs
COPY geotruss_core geotruss_core
COPY geotruss_rclpy geotruss_rclpy
COPY geotruss_planner geotruss_planner
COPY geotruss_control geotruss_control
COPY geotruss_hw geotruss_hw
COPY geotruss_recording geotruss_recording
COPY geotruss_bringup geotruss_bringup
WORKDIR /opt/geotruss/ros2_ws

# Every dependency a package.xml declares, by its rosdep key (apt packages, ROS packages and the
# keys whose installer is pip, such as casadi-pip).
RUN apt-get update \
    && rosdep update --rosdistro jazzy \
    && rosdep install --from-paths src --ignore-src -y --rosdistro jazzy \
    && rm -rf /var/lib/apt/lists/*

# Imports with no rosdep key: the lines of requirements-docker.txt that name a package built here.
# numpy stays the one ROS was built against (constraint file).
COPY docker/requirements-docker.txt /tmp/requirements-docker.txt
RUN python3 -c 'import numpy; print(f"numpy=={numpy.__version__}")' > /tmp/constraints.txt \
    && pkgs="$(ls src | paste -sd'|')" \
    && grep -E "#[^:]*\b(${pkgs})\b" /tmp/requirements-docker.txt > /tmp/requirements-image.txt \
    && pip3 install --no-cache-dir -c /tmp/constraints.txt -r /tmp/requirements-image.txt

RUN source /opt/ros/jazzy/setup.bash \
    && colcon build --event-handlers console_direct+ \
        --packages-up-to geotruss_bringup --cmake-args -DBUILD_TESTING=OFF \
    && rm -rf build log

# The recorder's default output is the relative directory "runs": the volume, from this WORKDIR.
RUN mkdir -p /var/lib/geotruss/runs
VOLUME ["/var/lib/geotruss/runs"]
WORKDIR /var/lib/geotruss

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
# Widen DDS discovery explicitly with: ... geotruss discovery_range:=SUBNET
CMD ["ros2", "launch", "geotruss_bringup", "robot.launch.py"]
