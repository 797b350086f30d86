"""Installs ``hybridnav-gym.pth`` beside the package (everything else is in pyproject.toml).

The .pth file's one line runs ``_hybridnav_gym.install()`` at interpreter start-up, so
that ``gymnasium.make("hybridnav/TargetReaching-v0")`` works with no import first (Gymnasium
1.x does not load the ``gymnasium.envs`` entry points; _hybridnav_gym.py says more).
``build_py`` puts it into regular wheels, ``editable_wheel`` into ``pip install -e``'s.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.command.editable_wheel import editable_wheel

PTH = "hybridnav-gym.pth"


class BuildPyWithPth(build_py):
    def run(self):
        super().run()
        self.copy_file(PTH, str(Path(self.build_lib, PTH)), preserve_mode=0)


class EditableWheelWithPth(editable_wheel):
    # the editable wheel's root is written from this directory (setuptools >= 64; a private
    # hook of setuptools' editable_wheel: tests/test_gym.py fails if the .pth goes missing)
    def _install_namespaces(self, installation_dir, pth_prefix):
        super()._install_namespaces(installation_dir, pth_prefix)
        shutil.copyfile(PTH, Path(installation_dir, PTH))


setup(cmdclass={"build_py": BuildPyWithPth, "editable_wheel": EditableWheelWithPth})
