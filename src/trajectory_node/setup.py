from setuptools import find_packages, setup

PACKAGE = "trajectory_node"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="rrcsim team",
    maintainer_email="rrcsim@example.org",
    description="The ISO 9283 test path and its inverse kinematics.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["trajectory_node = trajectory_node.trajectory_node:main"]},
)
