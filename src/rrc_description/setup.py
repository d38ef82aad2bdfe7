from setuptools import find_packages, setup

PACKAGE = "rrc_description"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["data/*.urdf", "data/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/urdf", ["rrc_description/data/rrc_k1607.urdf"]),
        (
            f"share/{PACKAGE}/config",
            ["rrc_description/data/drives.yaml", "rrc_description/data/payload.yaml"],
        ),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="rrcsim team",
    maintainer_email="rrcsim@example.org",
    description="URDF, drive and payload parameters of the RRC K-1607 arm, with validating "
    "loaders.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
