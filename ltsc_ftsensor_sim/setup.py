from glob import glob

from setuptools import find_packages, setup

package_name = "ltsc_ftsensor_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", glob("config/*.yaml")),
        (f"share/{package_name}/config/profiles", glob("config/profiles/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ltsc maintainers",
    maintainer_email="maintainers@ltsc.example.org",
    description="The handle: simulated ATI Mini45 with buttons, the moving median filter stage, "
    "an ATI Net F/T RDT client.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "ftsensor_sim_node = ltsc_ftsensor_sim.ftsensor_sim_node:main",
            "wrench_filter_node = ltsc_ftsensor_sim.wrench_filter_node:main",
            "netft_rdt_node = ltsc_ftsensor_sim.netft_rdt_node:main",
            "netft_rdt_simulator = ltsc_ftsensor_sim.netft.rdt_simulator:main",
        ],
    },
)
