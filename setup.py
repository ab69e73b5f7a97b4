"""ament_python packaging of fo_quad (also installable with pip)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "fo_quad"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["fo_quad_msgs*", "fo_quad_control*", "fo_quad_sim*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", sorted(glob("config/*.yaml") + glob("config/*.xml"))),
        ("share/" + package_name + "/config/foxglove", sorted(glob("config/foxglove/*.json"))),
        ("share/" + package_name + "/launch", sorted(glob("launch/*.launch.py"))),
        # Executables where `ros2 run fo_quad <exe>` looks (lib/<package>); pip ignores
        # setup.cfg's install_scripts, so they ship as data files too.
        ("lib/" + package_name, sorted(glob("scripts/*"))),
    ],
    python_requires=">=3.10",
    # Every entry has its rosdep key in package.xml (test_layers checks the pairing).
    # mcap: Writer.flush() (the recorder's chunk every 0.5 s) is public from the version tested.
    install_requires=["setuptools", "numpy", "numba", "scipy", "PyYAML", "rosbags>=0.11", "mcap>=1.6", "zstandard",
                      "lz4", "matplotlib", "dask[distributed]", "tqdm", "foxglove-sdk", "psutil"],
    extras_require={
        # ROS 2 Jazzy from PyPI wheels; on a full Jazzy install these come from the distro.
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-std-msgs", "ros-jazzy-geometry-msgs",
                "ros-jazzy-nav-msgs", "ros-jazzy-trajectory-msgs", "ros-jazzy-rosgraph-msgs",
                "ros-jazzy-rcl-interfaces", "ros-jazzy-ament-index-python", "ros-jazzy-visualization-msgs",
                "ros-jazzy-diagnostic-msgs"],
        "test": ["pytest", "hypothesis", "ruff", "import-linter", "mcap-ros2-support", "websockets", "wheel"],
    },
    zip_safe=True,
    maintainer="fo_quad maintainers",
    maintainer_email="maintainers@fo-quad.invalid",
    description="RBF-ADFOBC quadrotor SIL stack: plant, controllers, recording and analysis",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "fo-quad = fo_quad_sim.cli:main",
            "fo-quad-plant = fo_quad_sim.ros.plant:main",
            "fo-quad-reference = fo_quad_sim.ros.reference:main",
            "fo-quad-position-controller = fo_quad_control.ros.position:main",
            "fo-quad-attitude-controller = fo_quad_control.ros.attitude:main",
            "fo-quad-recorder = fo_quad_sim.ros.recorder:main",
            "fo-quad-foxglove = fo_quad_sim.ros.foxglove_bridge:main",
        ],
    },
)
