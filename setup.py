"""ament_python package cdpr_reconfig_ros (also a plain pip-installable package)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "cdpr_reconfig_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=[package_name, package_name + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", sorted(glob("config/*.yaml"))),
        ("share/" + package_name + "/launch", sorted(glob("launch/*.launch.py"))),
    ],
    python_requires=">=3.10",
    # Runtime deps; the ROS 2 ones (rclpy, cdpr_reconfig_interfaces, geometry_msgs, std_msgs)
    # come from the ROS prefix (apt or the ros-jazzy-* wheels), see package.xml.
    # rtree: trimesh's spatial index (hull_check's signed distances); matplotlib, tqdm: review reports;
    # foxglove-sdk: the live view's WebSocket server.
    install_requires=[
        "numpy",
        "scipy",
        "trimesh",
        "rtree",
        "PyYAML",
        "mcap",
        "mcap-ros2-support",
        "matplotlib",
        "tqdm",
        "foxglove-sdk",
    ],
    zip_safe=True,
    maintainer="cdpr_reconfig developers",
    maintainer_email="dev@example.com",
    description="Stability-checked cable reconfiguration planning for reconfigurable CDPRs, as ROS 2 nodes and a CLI",
    license="Apache-2.0",
    extras_require={"test": ["pytest", "pytest-xdist", "hypothesis", "rosbags"]},
    entry_points={
        "console_scripts": [
            "cdpr-reconfig = cdpr_reconfig_ros.cli:main",
            "winch_sim_node = cdpr_reconfig_ros.nodes.winch_sim_node:main",
            "planner_node = cdpr_reconfig_ros.nodes.planner_node:main",
            "cell_controller = cdpr_reconfig_ros.nodes.cell_controller:main",
        ],
    },
)
