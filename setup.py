"""The built package carries the generated model: ``generated/`` (the one written source, at the
repository's top level) is copied into it as ``tethered_uav/_generated`` when a wheel is built, and
it carries no ``derivation``: the SymPy derivation is for a checkout. An editable install reads the
checkout's ``generated/`` directly (``model.generated.generated_dir``) and makes the checkout's
``derivation`` importable."""
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

GENERATED = Path(__file__).resolve().parent / "generated"


class BuildWithModel(build_py):
    def run(self):
        super().run()
        if not self.editable_mode:
            if not (GENERATED / "manifest.json").is_file():
                raise SystemExit(f"{GENERATED / 'manifest.json'} is missing: run `make generate` before building")
            shutil.copytree(GENERATED, Path(self.build_lib) / "tethered_uav" / "_generated", dirs_exist_ok=True)
            shutil.rmtree(Path(self.build_lib) / "derivation", ignore_errors=True)


setup(cmdclass={"build_py": BuildWithModel})
