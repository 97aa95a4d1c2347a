"""ament_python package geotruss_hw (built by colcon, or pip-installed editable by
scripts/setup.sh)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "geotruss_hw"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    package_data={PACKAGE: ["geotruss.dbc"]},  # the CAN protocol (geotruss_hw.protocol)
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", sorted(glob("config/*.yaml"))),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="GeoTrussRover maintainers",
    maintainer_email="geotruss@example.com",
    description="GeoTrussRover CAN protocol, module emulator and hardware bridge node",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "geotruss-hw-bridge-node = geotruss_hw.bridge_node:main",
            "geotruss-hw-protocol = geotruss_hw.protocol_cli:main",
        ],
    },
)
