"""Exceptions raised by morphenv. Every one derives from :class:`MorphenvError`."""


class MorphenvError(Exception):
    """Base class of every morphenv error."""


class ParameterError(MorphenvError, ValueError):
    """A parameter, choice, action or measurement was refused: out of its valid range, unknown,
    not finite or of the wrong type or shape. Nothing changed.

    Attributes:
        name: the parameter, as the caller spelt it (dotted inside a table: ``gains.mmfac.roll.eta``),
            or None where the refusal is not about one parameter.
        valid: what it accepts (a range such as ``(0, 1]``, or the choices), or None where the
            message says it.

    Wrong types follow one rule everywhere: ``bool`` is never a number, ``int`` is accepted
    where a float is, ``None`` means the default, a ``str`` names a choice, a ``dict`` is a table.
    """

    def __init__(self, message: str, *, name: str | None = None, valid: str | None = None) -> None:
        super().__init__(message)
        self.name = name
        self.valid = valid

    def __reduce__(self):
        # Keyword-only attributes survive pickling (a refusal raised on a Ray or multiprocessing
        # worker arrives with its name and valid range).
        return (_rebuild, (type(self), str(self), self.name, self.valid))


class UnknownArgumentError(ParameterError, TypeError):
    """A keyword argument the callee does not take: a :class:`ParameterError` that is also the
    ``TypeError`` Python raises for an unexpected keyword, so either ``except`` catches it."""


class StateError(MorphenvError, RuntimeError):
    """A call the object's current state does not allow, such as a step before ``reset`` or
    after the episode ended. No parameter is wrong; call ``reset`` first. Nothing changed."""


class InternalError(MorphenvError, RuntimeError):
    """A bug inside morphenv's Rust core was caught at the boundary. Please report it."""


def _rebuild(cls: type[ParameterError], message: str, name: str | None, valid: str | None) -> ParameterError:
    return cls(message, name=name, valid=valid)
