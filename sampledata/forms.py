"""The table of certificate forms: one specification per form, written beside its LMIs.

A form says what one kind of certificate claims, how each of its matrices
scales with the time unit, in which normalised coordinates its margin is
verified, how its matrices are verified again from scratch, what loops it
applies to, and which public functions compute and search it. The module that
builds a form's LMIs registers it::

    PROP2 = Form.register(Form("PROP2", claim=..., rate_powers={"P": 0, ...}, verify=_verify, ...))

after which ``Form.PROP2`` is that specification, ``Form["PROP2"]`` looks it
up by name (an unknown name raises :class:`UnknownFormError`), and iterating
over ``Form`` gives every registered form. :mod:`sampledata.scaling` reads the
rate powers from the form, :func:`sampledata.verify_certificate` its
verification; nothing else lists the forms. The contributors' page "Adding a
certificate" walks through a new one.
"""

from __future__ import annotations

import string
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Iterator, Mapping

from .errors import InvalidValueError, UnknownFormError

if TYPE_CHECKING:  # the verification's types only: forms.py is imported before any of them
    from .results import Certificate, Status
    from .scaling import Normalisation

__all__ = ["Form"]


class _FormTable(type):
    """The metaclass that makes :class:`Form` its own table: ``Form.NAME``, ``Form["NAME"]``, ``list(Form)``."""

    _table: dict[str, "Form"]

    def __getattr__(cls, name: str) -> "Form":
        table = cls.__dict__.get("_table", {})  # not self._table: that lookup would recurse before it exists
        if name in table:
            return table[name]
        raise AttributeError(f"no certificate form {name!r} is registered; the forms are {sorted(table)}")

    def __getitem__(cls, name: str) -> "Form":
        if name not in cls._table:
            raise UnknownFormError(f"no certificate form {name!r} is registered; the forms are {sorted(cls._table)}")
        return cls._table[name]

    def __iter__(cls) -> Iterator["Form"]:
        return iter(list(cls._table.values()))

    def __len__(cls) -> int:
        return len(cls._table)

    def __contains__(cls, item: object) -> bool:
        return any(item is form for form in cls._table.values())


#: ``verify(norm, cert, matrices, margin, budget) -> (status, margin)``: the form's check of `matrices` (in the
#: normalised coordinates of `norm`) for the loop ``norm.system`` and the holds of `cert` (in seconds).
Verify = Callable[["Normalisation", "Certificate", Mapping[str, Any], float, int], tuple["Status", float]]
#: ``normalise(loop) -> Normalisation``: the coordinates and time unit the form's margin is verified in.
Normalise = Callable[[Any], "Normalisation"]


@dataclass(frozen=True, eq=False, repr=False)
class Form(metaclass=_FormTable):
    """Which certificate a :class:`~sampledata.Certificate` is, and everything the package needs to know of it.

    ``Form.PROP2`` etc. are the registered forms (compared by identity, like
    enum members); ``form.claim`` says exactly what a certificate of the form
    covers.

    Attributes
    ----------
    name : str
        Upper-case identifier, ``Form.<name>``.
    claim : str
        What a certificate covers: a :meth:`str.format` template whose fields
        (``{delta}``, ``{reaction_delay}``, ``{shortest_hold}``, and those a
        certificate class adds, :meth:`~sampledata.Certificate.claim_fields`)
        are filled with the certificate's numbers; literal braces are doubled.
    rate_powers : Mapping[str, int]
        Each matrix's power of the time scale ``c``: the matrix in the user's
        coordinates is ``c**k D^-1 M D^-1`` for the normalised ``M``
        (:mod:`sampledata.scaling`). Every matrix of a certificate needs one.
    applies_to : str
        The loops and delays the form is for.
    certificate, search : str
        The :mod:`sampledata` functions that compute one certificate and search
        the longest certifiable hold.
    verify : callable
        ``verify(norm, cert, matrices, margin, budget) -> (Status, margin)``:
        the form's own check of a certificate's `matrices`, already in the
        normalised coordinates of ``norm`` (:func:`sampledata.verify_certificate`).
    normalise : callable
        ``normalise(loop) -> Normalisation``: the coordinates and time unit the
        margin is verified in.
    """

    name: str
    claim: str
    rate_powers: Mapping[str, int]
    applies_to: str
    certificate: str
    search: str
    verify: Verify
    normalise: Normalise
    _table: ClassVar[dict[str, "Form"]] = {}

    def __post_init__(self) -> None:
        if not (self.name.isidentifier() and self.name.isupper()):
            raise InvalidValueError(f"name must be an upper-case identifier; got {self.name!r}")
        try:
            fields = [f for _, f, _, _ in string.Formatter().parse(self.claim) if f is not None]
        except ValueError as exc:
            raise InvalidValueError(f"claim must be a str.format template (double a literal brace): {exc}") from None
        if any(not f.isidentifier() for f in fields):
            raise InvalidValueError(f"claim's fields must be names such as {{delta}}; got {fields}")
        for key, power in self.rate_powers.items():
            if not isinstance(power, int) or isinstance(power, bool):
                raise InvalidValueError(f"rate_powers[{key!r}] must be an integer; got {power!r}")
        object.__setattr__(self, "rate_powers", MappingProxyType(dict(self.rate_powers)))

    @classmethod
    def register(cls, form: "Form") -> "Form":
        """Add `form` to the table; a name registered twice is an error.

        Parameters
        ----------
        form : Form

        Returns
        -------
        Form
            `form`, to be kept as the module's constant.
        """
        if form.name in cls._table:
            raise InvalidValueError(f"a certificate form {form.name!r} is registered already")
        cls._table[form.name] = form
        return form

    @property
    def title(self) -> str:
        """The form's name, as its claim opens."""
        return self.claim.split(":")[0]

    def powers(self, matrices: Mapping[str, Any]) -> Mapping[str, int]:
        """The rate powers of `matrices`; a matrix the form does not know is an error, never dropped.

        Parameters
        ----------
        matrices : Mapping[str, ndarray]

        Returns
        -------
        Mapping[str, int]
        """
        missing = sorted(set(matrices) - set(self.rate_powers))
        if missing:
            raise InvalidValueError(f"the form {self.name} has no rate power for the matrices {missing}")
        return self.rate_powers

    def __repr__(self) -> str:
        return f"<Form.{self.name}>"

    def __reduce__(self):
        # a registered form pickles by name, so that a certificate sent to a worker comes back with the same form
        return (_registered, (self.name,))


def _registered(name: str) -> Form:
    return Form[name]
