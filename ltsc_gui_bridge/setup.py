from glob import glob

from setuptools import find_packages, setup

package_name = "ltsc_gui_bridge"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ltsc maintainers",
    maintainer_email="maintainers@ltsc.example.org",
    description="robot_description, RViz markers and a browser GUI for ltsc.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "gui_bridge_node = ltsc_gui_bridge.gui_bridge_node:main",
        ],
    },
)
