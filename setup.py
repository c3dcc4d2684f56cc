"""ament_python packaging of tether_deployer (works with colcon and with plain pip)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "tether_deployer"

setup(
    name=package_name,
    version="0.1.0",
    # faultlab/ (the fault campaign and relay) is test tooling: not installed.
    packages=find_packages(exclude=["test", "test.*", "faultlab", "faultlab.*"]),
    # the one parameter table (core.schema reads it at import)
    package_data={package_name: ["parameters.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config",
         sorted(glob("config/*.yaml")) + sorted(glob("config/*.json"))),  # json: Foxglove
        ("share/" + package_name + "/launch", sorted(glob("launch/*.launch.py"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="tether_deployer maintainers",
    maintainer_email="tether-deployer@example.com",
    description="Control of a space-tether reel: physics core, ROS 2 nodes, command line.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "tether-deployer = tether_deployer.cli:main",
            "plant = tether_deployer.nodes.plant:main",
            "controller = tether_deployer.nodes.controller:main",
            "release_logic = tether_deployer.nodes.release_logic:main",
            "estimator = tether_deployer.nodes.estimator:main",
            "recorder = tether_deployer.nodes.recorder:main",
            "reel_driver = tether_deployer.nodes.reel_driver:main",
        ],
    },
)
