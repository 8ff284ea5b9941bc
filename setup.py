"""Build configuration of the compiled kernels (everything else lives in pyproject.toml).

Every ``.pyx`` file below ``policies/`` and ``envs/`` becomes an extension module of the
matching ``mp_gym`` sub-package. Compiler directives are set once here; set
``MP_GYM_BOUNDSCHECK=1`` when building to turn bounds and wrap-around checks back on for
debugging (``MP_GYM_BOUNDSCHECK=1 pip install -e . --no-build-isolation``).
Shared ``.pxd`` files are cimported by their bare name (``from _dmp_core cimport ...``):
the folders are on the Cython include path.
"""

import importlib.util
import os
from pathlib import Path

import numpy
from Cython.Build import cythonize
from setuptools import Extension, setup

HERE = Path(__file__).parent
PACKAGE_OF_FOLDER = {"policies": "mp_gym.policies", "envs": "mp_gym.envs"}
# mujoco's C headers (declarations of mjData/mjModel fields read by the env kernels); mujoco is
# a build requirement pinned to the runtime version, so the struct layout matches.
MUJOCO_INCLUDE = str(
    Path(importlib.util.find_spec("mujoco").submodule_search_locations[0]) / "include"
)
DEBUG = os.environ.get("MP_GYM_BOUNDSCHECK", "0") == "1"

DIRECTIVES = {
    "language_level": 3,
    "boundscheck": DEBUG,
    "wraparound": DEBUG,
    "initializedcheck": DEBUG,
    "cdivision": True,
    "embedsignature": False,
}


def _extensions() -> list[Extension]:
    extensions = []
    for folder, package in PACKAGE_OF_FOLDER.items():
        for pyx in sorted((HERE / folder).rglob("*.pyx")):
            relative = pyx.relative_to(HERE / folder).with_suffix("")
            name = ".".join([package, *relative.parts])
            extensions.append(
                Extension(
                    name,
                    [str(pyx.relative_to(HERE))],
                    include_dirs=[numpy.get_include(), str(HERE / folder), MUJOCO_INCLUDE],
                    define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")],
                    extra_compile_args=["-O3", "-fopenmp-simd"],
                )
            )
    return extensions


setup(
    ext_modules=cythonize(
        _extensions(),
        compiler_directives=DIRECTIVES,
        include_path=[str(HERE / folder) for folder in PACKAGE_OF_FOLDER],
    )
)
