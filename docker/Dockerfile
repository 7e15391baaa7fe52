# ROS 2 Jazzy image of the TDCR stack, built with colcon the way a ROS user builds it.
#
#   docker build -f docker/Dockerfile -t tdcr:jazzy .       # from the repository root
#   docker run --rm tdcr:jazzy                              # runs the simulated rig demo
#   docker run --rm -it tdcr:jazzy bash                     # a shell with the workspace sourced
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    PYTHONUNBUFFERED=1

WORKDIR /ws

# rosdep keys the public database lacks for Ubuntu 24.04 (see docker/rosdep-overrides.yaml);
# 10-* sorts before the image's 20-default.list, so these definitions win.
COPY docker/rosdep-overrides.yaml /etc/ros/rosdep/tdcr-overrides.yaml
RUN echo "yaml file:///etc/ros/rosdep/tdcr-overrides.yaml" \
        > /etc/ros/rosdep/sources.list.d/10-tdcr.list

# System dependencies from the package manifests only, so this layer is rebuilt only when a
# package.xml changes.
COPY src/tdcr_msgs_py/package.xml   src/tdcr/src/tdcr_msgs_py/package.xml
COPY src/tdcr_model/package.xml     src/tdcr/src/tdcr_model/package.xml
COPY src/tdcr_driver/package.xml    src/tdcr/src/tdcr_driver/package.xml
COPY src/tdcr_softening/package.xml src/tdcr/src/tdcr_softening/package.xml
RUN apt-get update \
    && rosdep update --rosdistro "$ROS_DISTRO" \
    && rosdep install --from-paths src --ignore-src --rosdistro "$ROS_DISTRO" -y \
    && rm -rf /var/lib/apt/lists/*

# rosbags (the recorder) has no rosdep key: from PyPI.
RUN apt-get update && apt-get install -y --no-install-recommends python3-pip \
    && pip3 install --break-system-packages rosbags==0.11.9 \
    && rm -rf /var/lib/apt/lists/*

# The whole repository (see .dockerignore), then the colcon build.
COPY . src/tdcr
RUN source "/opt/ros/$ROS_DISTRO/setup.bash" \
    && colcon build --event-handlers console_cohesion+ \
    && rm -rf build log

# Every container shell and command sees the workspace (ros_entrypoint.sh sources ROS itself).
RUN sed --in-place --expression '$isource "/ws/install/setup.bash"' /ros_entrypoint.sh

# The simulated rig: the whole graph, the demo sequence and its summary.
CMD ["ros2", "run", "tdcr_softening", "tdcr_rig", "--out", "/tmp/runs/demo"]
