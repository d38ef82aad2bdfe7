from setuptools import find_packages, setup

PACKAGE = "arm_sim_node"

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
    description="The simulated arm: rigid-body dynamics, flexible drives, analog torque and "
    "velocity loops, safety.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["arm_sim_node = arm_sim_node.arm_sim_node:main"]},
)
