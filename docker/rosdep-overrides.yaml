# rosdep keys used by this stack that the public rosdistro database does not resolve on every
# platform the stack targets. Register this file *before* the default sources, e.g.
#   echo "yaml file://$PWD/docker/rosdep-overrides.yaml" \
#     | sudo tee /etc/ros/rosdep/sources.list.d/10-tdcr.list && rosdep update
# (rosdep takes the first definition of a key, and reads sources.list.d/ in file-name order.)

# Upstream lists python3-numba for Ubuntu bionic and focal only; Ubuntu 24.04 (noble, the base
# of ROS 2 Jazzy) and Debian ship it as python3-numba.
python3-numba:
  debian: [python3-numba]
  ubuntu: [python3-numba]
