"""Layout and build hook of the duav Python package (metadata in pyproject.toml): runs lcm-gen --python from
the `lcm` wheel (a build requirement, 1.5.3 like the C++ side) on lcmtypes/*.lcm and puts the
generated modules (duav/<type>_t.py) into the package, so `from duav import state_t` works from
an installed copy with no build tree. duav/__init__.py imports whatever *_t modules it finds."""

import pathlib
import shutil
import subprocess
import tempfile

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = pathlib.Path(__file__).resolve().parent


def lcm_gen() -> str:
    """The native lcm-gen of the lcm wheel (<site-packages>/bin), else lcm-gen on PATH."""
    try:
        import lcm

        native = pathlib.Path(lcm.__file__).resolve().parents[1] / "bin" / "lcm-gen"
        if native.is_file():
            return str(native)
    except ImportError:
        pass
    found = shutil.which("lcm-gen")
    if not found:
        raise RuntimeError("lcm-gen not found: the build needs the `lcm` package (pip install lcm==1.5.3)")
    return found


def generate_lcm_types(package_dir: pathlib.Path) -> None:
    sources = sorted(str(p) for p in (HERE / "lcmtypes").glob("*.lcm"))
    if not sources:
        raise RuntimeError(f"no LCM types in {HERE / 'lcmtypes'}")
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([lcm_gen(), "--python", "--python-no-init", "--ppath", tmp, *sources],
                       check=True)
        package_dir.mkdir(parents=True, exist_ok=True)
        for module in sorted((pathlib.Path(tmp) / "duav").glob("*_t.py")):
            shutil.copyfile(module, package_dir / module.name)


class BuildPyWithLcmTypes(build_py):
    def run(self):
        super().run()
        # Editable installs import python/duav/ in place (the generated files are in .gitignore).
        editable = getattr(self, "editable_mode", False)
        generate_lcm_types(HERE / "python" / "duav" if editable
                           else pathlib.Path(self.build_lib) / "duav")


setup(package_dir={"": "python"},
      packages=["duav", "duav.plot"],
      package_data={"duav": ["columns.csv"]},
      cmdclass={"build_py": BuildPyWithLcmTypes},
      # setuptools' scratch folder, away from CMake's build/.
      options={"build": {"build_base": "build-python"}})
