from setuptools import find_packages, setup

PACKAGE = "torque_loop_node"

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
    description="RRC torque-loop transfer functions, pole-placement designs and the 1 kHz "
    "discrete model-following loop (CTDMF).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["torque_loop_node = torque_loop_node.torque_loop_node:main"]
    },
)
