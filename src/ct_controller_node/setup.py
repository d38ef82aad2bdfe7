from setuptools import find_packages, setup

PACKAGE = "ct_controller_node"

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
    description="The 40 Hz motion controllers: PD, computed torque, Equivalent Computed Torque.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["ct_controller_node = ct_controller_node.ct_controller_node:main"]
    },
)
