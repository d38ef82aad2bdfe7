from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "rrc_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", [str(p) for p in Path("config").glob("*.yaml")]),
        (
            f"share/{PACKAGE}/config/launch",
            [str(p) for p in sorted(Path("config/launch").glob("*.yaml"))],
        ),
        (f"share/{PACKAGE}/launch", [str(p) for p in sorted(Path("launch").glob("*.launch.xml"))]),
        (f"share/{PACKAGE}/foxglove", ["foxglove/rrcsim.json"]),
        (f"share/{PACKAGE}/rviz", ["rviz/rrcsim.rviz"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="rrcsim team",
    maintainer_email="rrcsim@example.org",
    description="The node graph's tooling (bring-up, launch files, recorder, replay, "
    "introspection, swaps, composition, Foxglove, soak) and the rrcsim command, which dispatches "
    "to the simulator, the studies and the bags.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["rrcsim = rrc_bringup.cli:main"]},
)
