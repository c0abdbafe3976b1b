"""Every public function and method documents every parameter and what it returns.

In the spirit of python-control's ``control/tests/docstrings_test.py``, with
numpydoc's own validator: a docstring that drifts from its signature fails here.
"""

import dataclasses
import enum
import importlib
import inspect

import numpydoc.validate
import pytest

from public_api import MODULES

#: numpydoc checks enforced: no docstring, undocumented or unknown parameters,
#: no Returns section.
CHECKS = {"GL08", "PR01", "PR02", "RT01"}


def _public_callables():
    seen = set()
    for modname in MODULES:
        mod = importlib.import_module(modname)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.ismodule(obj) or not callable(obj) or id(obj) in seen:
                continue
            seen.add(id(obj))
            home = f"{obj.__module__}.{obj.__qualname__}"
            if inspect.isclass(obj):
                if issubclass(obj, (BaseException, enum.Enum)):
                    continue
                yield home, obj, "class"
                for meth_name, meth in vars(obj).items():
                    if meth_name.startswith("_") or not inspect.isfunction(meth):
                        continue
                    yield f"{home}.{meth_name}", meth, "method"
            else:
                yield home, obj, "function"


CALLABLES = sorted(_public_callables(), key=lambda item: item[0])


def errors_of(qualname: str, obj, kind: str) -> list[tuple[str, str]]:
    """The enforced numpydoc errors of one public callable."""
    found = [(code, msg) for code, msg in numpydoc.validate.validate(qualname)["errors"] if code in CHECKS]
    if kind == "class" and dataclasses.is_dataclass(obj):
        # A dataclass documents its fields as Attributes, which are its parameters.
        found = [(code, msg) for code, msg in found if code not in ("PR01", "PR02")]
    if kind == "class":
        found = [(code, msg) for code, msg in found if code != "RT01"]
    if kind == "method" and isinstance(inspect.getattr_static(obj, "__wrapped__", None), property):
        found = [(code, msg) for code, msg in found if code != "RT01"]
    return found


@pytest.mark.parametrize("qualname, obj, kind", CALLABLES, ids=[c[0] for c in CALLABLES])
def test_public_docstring_documents_its_signature(qualname, obj, kind):
    assert errors_of(qualname, obj, kind) == []


def test_the_check_catches_drift():
    def drifted(sys, delta, margin=1.0):
        """Do something.

        Parameters
        ----------
        sys : object
        """
        return delta

    drifted.__module__ = __name__
    globals()["drifted"] = drifted
    codes = {code for code, _ in errors_of(f"{__name__}.drifted", drifted, "function")}
    assert codes == {"PR01", "RT01"}
