from glob import glob

from setuptools import find_packages, setup

package_name = "ltsc_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", glob("config/*.yaml")),
        (f"share/{package_name}/launch", glob("launch/*.launch.py")),
        (f"share/{package_name}/urdf", glob("urdf/*.urdf")),
        (f"share/{package_name}/scenarios", glob("scenarios/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ltsc maintainers",
    maintainer_email="maintainers@ltsc.example.org",
    description="Learned task space control: core, controller and state nodes, launcher, bags.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller_node = ltsc_control.nodes.controller_node:main",
            "state_node = ltsc_control.nodes.state_node:main",
            "ltsc = ltsc_control.cli.main:main",
        ],
    },
)
