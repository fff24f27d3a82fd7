# Environment for using the ROS 2 Jazzy prefix inside the project's .venv.
# Source it from bash (the Makefile does):   source tools/ros_env.sh
# VENV may be set beforehand; default: <repo>/.venv (located from this file).
#
# Nothing here is required just to *import* rclpy or cdpr_reconfig_interfaces with
# .venv/bin/python: everything is installed into the venv prefix, and the ros-wheels-bootstrapper
# .pth re-executes the interpreter with LD_LIBRARY_PATH=<venv>/lib. These variables make the
# prefix visible to CMake/colcon, ament_index and child processes, and pin the middleware.

if [ -n "${BASH_SOURCE:-}" ]; then
  _cdpr_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
else
  _cdpr_root=$PWD
fi
VENV=${VENV:-$_cdpr_root/.venv}
unset _cdpr_root

_cdpr_prepend() {  # _cdpr_prepend VAR DIR: put DIR first in the colon list VAR, once
  eval "_cur=\${$1:-}"
  case ":$_cur:" in
    *":$2:"*) ;;
    *) if [ -n "$_cur" ]; then eval "export $1=\"\$2:\$_cur\""; else eval "export $1=\"\$2\""; fi ;;
  esac
  unset _cur
}

export VIRTUAL_ENV="$VENV"
_cdpr_prepend PATH "$VENV/bin"
_cdpr_prepend AMENT_PREFIX_PATH "$VENV"
_cdpr_prepend CMAKE_PREFIX_PATH "$VENV"
_cdpr_prepend LD_LIBRARY_PATH "$VENV/lib"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_VERSION=2
export ROS_DISTRO=jazzy
export ROS_PYTHON_VERSION=3
unset -f _cdpr_prepend
