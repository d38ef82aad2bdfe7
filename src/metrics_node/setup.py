from setuptools import find_packages, setup

PACKAGE = "metrics_node"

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
    description="ISO 9283 path metrics: cornering overshoot, path accuracy, L2 and orientation "
    "errors.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["metrics_node = metrics_node.metrics_node:main"]},
)
