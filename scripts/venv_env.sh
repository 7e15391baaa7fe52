# shellcheck shell=bash
# Sourced by scripts/setup_venv.sh, run.sh and test.sh: the environment for building and
# running the stack in the venv. Expects VENV (the venv's path) to be set.

# A sourced ROS 2 installation (/opt/ros/<distro>/setup.bash, a colcon workspace) would mix its
# Python packages (PYTHONPATH wins over the venv) and shared libraries with the venv's ROS
# wheels, whose bootstrapper puts LD_LIBRARY_PATH entries in no fixed order. Drop it here.
if [[ -n "${ROS_DISTRO:-}${COLCON_PREFIX_PATH:-}" ]] \
    || [[ -n "${AMENT_PREFIX_PATH:-}" && "${AMENT_PREFIX_PATH}" != "$VENV" ]]; then
    echo "note: ignoring the sourced ROS environment (${ROS_DISTRO:-workspace}); using $VENV" >&2
    unset PYTHONPATH LD_LIBRARY_PATH CMAKE_PREFIX_PATH COLCON_PREFIX_PATH \
        ROS_DISTRO ROS_VERSION ROS_PYTHON_VERSION
fi
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
# ament_index_python (get_package_share_directory) finds the venv's share/ folder through this.
export AMENT_PREFIX_PATH="$VENV"
