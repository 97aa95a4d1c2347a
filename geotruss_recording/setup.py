"""ament_python package geotruss_recording (built by colcon, or pip-installed editable by
scripts/setup.sh)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "geotruss_recording"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", sorted(glob("config/*.yaml"))),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="GeoTrussRover maintainers",
    maintainer_email="geotruss@example.com",
    description="GeoTrussRover MCAP recorder, run verdict, analysis and replay",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "geotruss-recorder-node = geotruss_recording.recorder_node:main",
            "geotruss-analyze = geotruss_recording.analyze:main",
            "geotruss-replay = geotruss_recording.replay:main",
            "geotruss-bag-recover = geotruss_recording.bag_recover:main",
            "geotruss-state-publisher = geotruss_recording.state_publisher_node:main",
            "geotruss-live-view-node = geotruss_recording.live_view_node:main",
            "geotruss-foxglove-export = geotruss_recording.live_export:main",
        ],
    },
)
