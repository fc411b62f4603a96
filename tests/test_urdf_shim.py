"""The old module path `kinchain.urdf` (moved to `kinchain.io.urdf` in 0.2.0) still works and warns."""

import subprocess
import sys


def test_old_urdf_path_warns_and_reexports_the_new_module():
    code = ("import warnings; warnings.simplefilter('error', DeprecationWarning)\n"
            "try:\n"
            "    import kinchain.urdf\n"
            "except DeprecationWarning as w:\n"
            "    print('warned:', w)\n"
            "warnings.simplefilter('ignore')\n"
            "import kinchain.urdf as old, kinchain.io.urdf as new\n"
            "print(all(getattr(old, n) is getattr(new, n) for n in new.__all__),\n"
            "      sorted(old.__all__) == sorted(new.__all__))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out[0].startswith("warned: kinchain.urdf moved to kinchain.io.urdf") and "0.4.0" in out[0]
    assert out[1] == "True True"
