"""SpecError and the pieces of its one-line messages: where (a field's path), what the
user wrote (quoted as YAML spells it) and what they probably meant."""

from __future__ import annotations

import difflib
import numbers
from typing import Any, Iterable, Mapping, Sequence

from pydantic import ValidationError


class SpecError(ValueError):
    """A spec that breaks a rule: ``path`` names the field ("rewards[1].tol_max",
    "" for the file as a whole), ``rule`` says what is wrong, in one line."""

    def __init__(self, path: str | tuple, rule: str):
        self.loc: tuple = path if isinstance(path, tuple) else ()
        self.path: str = format_path(path) if isinstance(path, tuple) else path
        self.rule: str = rule
        super().__init__(f"{self.path}: {rule}" if self.path else rule)


def format_path(loc: Iterable) -> str:
    """("rewards", 1, "tol_max") -> "rewards[1].tol_max". A key that is empty or holds a
    line break or another unprintable character is quoted (``'\\n'``), so that the
    message stays one line."""
    out = ""
    for part in loc:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        else:
            text = str(part)
            text = text if text.isprintable() and text else repr(text)
            out += f".{text}" if out else text
    return out


def fail(rule: str, *loc) -> SpecError:
    """An error at ``loc``, relative to the model (or field) being validated."""
    return SpecError(tuple(loc), rule)


def show(value: Any) -> str:
    """A value as a message quotes it: YAML spellings for null and booleans."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return num(value)
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return "a list"
    return type(value).__name__


def show_key(key: Any) -> str:
    """A mapping key as a path part: itself when it is a string."""
    return key if isinstance(key, str) else show(key)


def num(value: float) -> str:
    """A number the user wrote, exactly (2.0, 0.005, nan, inf)."""
    if isinstance(value, numbers.Integral):
        return str(int(value))
    return repr(float(value))


def computed(value: float) -> str:
    """A number we computed (a sum, a ratio), without float noise."""
    return f"{value:.10g}"


def suggest(word: Any, options: Iterable[str]) -> str | None:
    """The option the user most likely meant, or None."""
    if not isinstance(word, str) or not word:
        return None
    options = list(options)
    lower = {o.lower(): o for o in options}
    if word.lower() in lower:
        return lower[word.lower()]
    prefixed = [o for o in options if o.lower().startswith(word.lower())]
    if len(prefixed) == 1 and len(word) >= 2:
        return prefixed[0]
    cutoff = 0.6 if len(word) > 3 else 0.75  # 'gpu' is not a typo of 'cpu'
    close = difflib.get_close_matches(word.lower(), list(lower), n=1, cutoff=cutoff)
    return lower[close[0]] if close else None


def hint(word: Any, options: Sequence[str], known: str = "known") -> str:
    """' (did you mean 'x'?)' or ' (known: a, b, c)'; '' when there is nothing to list."""
    guess = suggest(word, options)
    if guess is not None:
        return f" (did you mean {guess!r}?)"
    return f" ({known}: {', '.join(options)})" if options else ""


def from_validation_error(exc: ValidationError) -> SpecError:
    """pydantic's first error -> one line: the field's path and the rule."""
    err = exc.errors(include_url=False)[0]
    loc = tuple(err["loc"])
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, SpecError):
        return SpecError(loc + cause.loc, cause.rule)
    if "[key]" in loc:  # a mapping key of the wrong type
        at = loc.index("[key]")
        return SpecError(loc[:at - 1], f"keys must be strings (got {show(loc[at - 1])})")
    if isinstance(cause, ValueError):
        return SpecError(loc, str(cause))
    return SpecError(loc, _pydantic_rule(err["type"], err.get("input"), err["msg"]))


def _pydantic_rule(kind: str, value: Any, message: str) -> str:
    """The rule of an error that pydantic raised itself (not one of our validators)."""
    if kind == "missing":
        return "required key missing"
    if kind in ("model_type", "model_attributes_type", "dict_type", "mapping_type"):
        return f"must be a mapping (got {show(value)})"
    if kind in ("list_type", "tuple_type"):
        return f"must be a list (got {show(value)})"
    if kind == "string_type":
        return f"must be a string (got {show(value)})"
    return f"{message} (got {show(value)})"
