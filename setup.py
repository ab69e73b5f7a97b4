"""ament_python packaging of fo_quad (also installable with pip)."""

from glob import glob

from setuptools import setup

package_name = "fo_quad"

setup(
    name=package_name,
    version="0.1.0",
    packages=["fo_quad_sim", "fo_quad_control", "fo_quad_msgs"],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", sorted(glob("config/*.yaml") + glob("config/*.xml"))),
    ],
    python_requires=">=3.10",
    install_requires=["setuptools", "numpy", "scipy", "PyYAML"],
    extras_require={"test": ["pytest", "hypothesis"]},
    zip_safe=True,
    maintainer="fo_quad maintainers",
    maintainer_email="maintainers@fo-quad.invalid",
    description="RBF-ADFOBC quadrotor SIL stack: plant, controllers, recording and analysis",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "fo-quad = fo_quad_sim.cli:main",
        ],
    },
)
