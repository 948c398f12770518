# Run under YADE after scripts/build_plugin.sh (it does: yade -n -x tests/yade_lbmdem_import.py):
# the installed lbmdem imports in YADE's interpreter and finds the lbm-server copied beside it.
import os

import lbmdem
from lbmdem import _native

assert isinstance(lbmdem.PROTOCOL_VERSION, int), lbmdem.PROTOCOL_VERSION
assert issubclass(lbmdem.LbmdemError, RuntimeError)
assert lbmdem.LbmdemError.__module__ == "lbmdem", lbmdem.LbmdemError.__module__
assert lbmdem.LbmdemError is _native.LbmdemError

os.environ.pop("LBMDEM_SERVER", None)
pkgdir = os.path.dirname(lbmdem.__file__)
assert os.path.dirname(_native.__file__) == pkgdir
found = lbmdem.server_path()
assert str(found) == os.path.join(pkgdir, "lbm-server"), found

# An explicit $LBMDEM_SERVER wins, and a wrong one is an error rather than a silent fallback.
os.environ["LBMDEM_SERVER"] = "/bin/true"
assert str(lbmdem.server_path()) == "/bin/true"
os.environ["LBMDEM_SERVER"] = "/nonexistent/lbm-server"
try:
    lbmdem.server_path()
except lbmdem.LbmdemError as e:
    assert "LBMDEM_SERVER" in str(e), e
else:
    raise AssertionError("server_path() accepted a missing $LBMDEM_SERVER")
del os.environ["LBMDEM_SERVER"]

print("lbmdem check:", lbmdem.PROTOCOL_VERSION, found)
