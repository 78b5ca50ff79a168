"""X3D field types: parse XML attribute strings into typed, read-only values.

This is the only place that knows how an attribute string spells a value.
Values after parsing:

* SFBool → ``bool``; SFInt32 → ``int``; SFFloat/SFDouble/SFTime → ``float``
* SFVec2f/SFVec3f/SFVec3d/SFColor/SFColorRGBA/SFRotation → ``(k,) float64``
* MFInt32 → ``(n,) int64``; MFFloat/MFTime/MFDouble → ``(n,) float64``
* MFVec2f, MFVec3f, MFColor, MFColorRGBA, MFRotation → ``(n, k) float64``
* SFString → ``str``; MFString → ``tuple[str, ...]``; SFImage → ``(w, h, c, pixels)``
* SFNode → node or ``None``; MFNode → ``tuple`` of nodes

Arrays are returned read-only so that a loaded scene cannot be changed by
accident; animation derives new values instead of writing into these.
Separators are white space and commas, as the XML encoding allows.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

_SPLIT = re.compile(r"[\s,]+")


class FieldParseError(ValueError):
    """An attribute string that is not a value of the field's type."""


def _tokens(text: str) -> list[str]:
    # The same tokens as splitting on _SPLIT and dropping empty ones, several times faster.
    return text.replace(",", " ").split()


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


# Numbers are ASCII (ISO/IEC 19776-1 5.3): Python's float() and int() would also take
# Unicode digits and "1_000", which no X3D reader does; they are refused here.
_NOT_NUMERIC = re.compile(r"[^0-9A-Za-z.+\-\s,]")
INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1


def _check_chars(text: str, what: str, kind: str) -> None:
    found = _NOT_NUMERIC.search(text)
    if found:
        bad = next(t for t in _tokens(text) if _NOT_NUMERIC.search(t))
        raise FieldParseError(f"{bad!r} is not {kind} ({what})")


def _floats(text: str, what: str) -> np.ndarray:
    _check_chars(text, what, "a number")
    tokens = _tokens(text)
    try:
        values = np.array(tokens, dtype=np.float64)
    except ValueError:
        bad = next((t for t in tokens if not _is_float(t)), text)
        raise FieldParseError(f"{_clip(bad)!r} is not a number ({what})") from None
    return values


def _is_float(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


class _OutOfRange(FieldParseError):
    """An integer token with more digits than any 32-bit value has."""

    def __init__(self, token: str):
        super().__init__(token)
        self.token = token


#: Most significant digits a 32-bit integer has (decimal, hexadecimal).  Longer tokens are
#: refused before conversion: Python's int() of thousands of digits is slow, and str()
#: of the result raises ValueError (the int-string conversion limit).
_MAX_DIGITS = {10: 10, 16: 8}


_HEX = frozenset("0123456789abcdefABCDEF")


def _int(token: str) -> int:
    base = 16 if token[:2] in ("0x", "0X") else 10
    digits = (token[2:] if base == 16 else token.lstrip("+-")).lstrip("0")
    if len(digits) > _MAX_DIGITS[base] and digits.isascii() and (
            digits.isdigit() if base == 10 else all(c in _HEX for c in digits)):
        raise _OutOfRange(token)
    return int(token, base)


def _range_error(token: str, what: str) -> FieldParseError:
    return FieldParseError(f"{_clip(token)} is outside the 32-bit range of {what}")


def _ints(text: str, what: str) -> np.ndarray:
    _check_chars(text, what, "an integer")
    tokens = _tokens(text)
    try:
        values = np.array(tokens, dtype=np.int64)        # decimal tokens: parsed in C
    except (ValueError, OverflowError):
        try:
            values = [_int(t) for t in tokens]           # hexadecimal ones, or an error
        except _OutOfRange as exc:
            raise _range_error(exc.token, what) from None
        except ValueError:
            bad = next((t for t in tokens if not _is_int(t)), text)
            raise FieldParseError(f"{_clip(bad)!r} is not an integer ({what})") from None
        if any(not INT32_MIN <= v <= INT32_MAX for v in values):
            bad = next(t for t, v in zip(tokens, values) if not INT32_MIN <= v <= INT32_MAX)
            raise _range_error(bad, what)
        values = np.array(values, dtype=np.int64)
    if values.size and (values.min() < INT32_MIN or values.max() > INT32_MAX):
        bad = values[(values < INT32_MIN) | (values > INT32_MAX)][0]
        raise FieldParseError(f"{bad} is outside the 32-bit range of {what}")
    return values


def _is_int(token: str) -> bool:
    try:
        _int(token)
    except ValueError:
        return False
    return True


def _clip(token: str, limit: int = 40) -> str:
    return token if len(token) <= limit else token[:limit] + "…"


def _bool(token: str) -> bool:
    low = token.lower()
    if low == "true":
        return True
    if low == "false":
        return False
    raise FieldParseError(f"{token!r} is not TRUE or FALSE")


_STRING = re.compile(r'"((?:[^"\\]|\\.)*)"')


@dataclasses.dataclass(frozen=True)
class FieldType:
    """One X3D field type: its name, how many numbers make one value (``width``),
    and whether it holds many values (``multi``)."""

    name: str
    kind: str          # "bool" | "int" | "float" | "string" | "node" | "image"
    width: int = 1
    multi: bool = False

    @property
    def single(self) -> bool:
        """A single-precision type (SFFloat, SFVec3f, SFColor, …): values beyond
        ±FLT_MAX are infinite there, and are refused like inf itself."""
        return self.kind == "float" and self.name not in _DOUBLE_TYPES

    @property
    def is_node(self) -> bool:
        return self.kind == "node"

    # -- parsing ---------------------------------------------------------
    def parse(self, text: str):
        """Parse an attribute string; raise :class:`FieldParseError`."""
        if self.kind == "node":
            raise FieldParseError(f"{self.name} fields take child elements, not attributes")
        if self.kind == "string":
            return self._parse_string(text)
        if self.kind == "image":
            return self._parse_image(text)
        if self.kind == "bool":
            values = [_bool(t) for t in _tokens(text)]
            if self.multi:
                return tuple(values)
            if len(values) != 1:
                raise FieldParseError(f"expected one TRUE or FALSE, got {len(values)} values")
            return values[0]
        array = _ints(text, self.name) if self.kind == "int" else _floats(text, self.name)
        if self.kind == "float" and not np.all(np.isfinite(array)):
            raise FieldParseError(f"{int(np.sum(~np.isfinite(array)))} value(s) are NaN or infinite")
        if self.single and array.size and np.abs(array).max() > FLT_MAX:
            count = int(np.sum(np.abs(array) > FLT_MAX))
            raise FieldParseError(f"{count} value(s) beyond ±{FLT_MAX:.7g}, the single-precision "
                                  f"range of {self.name} (use a double type: SFVec3d, "
                                  "CoordinateDouble)")
        return self.from_array(array)

    def from_array(self, array: np.ndarray):
        """Shape a flat array of numbers into this type's value (checks the count)."""
        if self.multi:
            if self.width == 1:
                return _frozen(np.asarray(array))
            if array.size % self.width:
                raise FieldParseError(
                    f"{array.size} numbers do not make whole {self.name} values "
                    f"of {self.width} numbers each")
            return _frozen(array.reshape(-1, self.width))
        if array.size != self.width:
            raise FieldParseError(f"expected {self.width} number(s) for {self.name}, got {array.size}")
        if self.width == 1:
            return int(array[0]) if self.kind == "int" else float(array[0])
        return _frozen(array)

    def _parse_string(self, text: str):
        if not self.multi:
            return text
        found = _STRING.findall(text)
        if not found:
            # An unquoted single value, as some authoring tools write.
            return (text.strip(),) if text.strip() else ()
        return tuple(s.replace('\\"', '"').replace("\\\\", "\\") for s in found)

    def _parse_image(self, text: str):
        _check_chars(text, "SFImage", "an integer")
        tokens = _tokens(text)
        if len(tokens) < 3:
            raise FieldParseError("SFImage needs width, height and components")
        try:
            numbers = [_int(t) for t in tokens]
        except _OutOfRange as exc:
            raise FieldParseError(f"SFImage value {_clip(exc.token)} is outside the 32-bit "
                                  "range (width, height, components, pixels 0xRRGGBBAA)") \
                from None
        except ValueError:
            raise FieldParseError("SFImage values must be integers") from None
        w, h, c = numbers[:3]
        if not (0 <= w <= INT32_MAX and 0 <= h <= INT32_MAX and 0 <= c <= 4):
            raise FieldParseError("SFImage header (width height components) is invalid: "
                                  "sizes must be 0 to 2³¹−1, components 0 to 4")
        pixels = numbers[3:]
        if len(pixels) != w * h:
            raise FieldParseError(f"SFImage {w}x{h} needs {w * h} pixels, got {len(pixels)}")
        # A pixel packs c bytes (0xRRGGBBAA at most).
        top = 1 << (8 * max(c, 1))
        if pixels and (min(pixels) < 0 or max(pixels) >= top):
            raise FieldParseError(f"SFImage pixels with {c} component(s) must be in "
                                  f"[0, {top - 1:#x}]")
        return (w, h, c, _frozen(np.array(pixels, dtype=np.int64)))

    # -- values ----------------------------------------------------------
    def frozen(self, default):
        """The default as a typed read-only value of this type."""
        if self.kind == "node":
            return () if self.multi else None
        if self.kind in ("string", "bool"):
            if self.multi:
                return tuple(default or ())
            return default
        if self.kind == "image":
            return default if default is not None else (0, 0, 0, _frozen(np.zeros(0, np.int64)))
        dtype = np.int64 if self.kind == "int" else np.float64
        if not self.multi and self.width == 1:
            return int(default) if self.kind == "int" else float(default)
        array = np.array(default if default is not None else [], dtype=dtype).reshape(-1)
        return self.from_array(array)


#: Largest finite IEEE single-precision value.
FLT_MAX = float(np.finfo(np.float32).max)
#: Field types of double precision; every other float type is single precision.
_DOUBLE_TYPES = {"SFDouble", "MFDouble", "SFTime", "MFTime", "SFVec2d", "MFVec2d", "SFVec3d",
                 "MFVec3d", "SFVec4d", "MFVec4d", "SFMatrix3d", "MFMatrix3d", "SFMatrix4d",
                 "MFMatrix4d"}


def _t(name, kind, width=1, multi=False):
    return FieldType(name, kind, width, multi)


SFBool = _t("SFBool", "bool")
MFBool = _t("MFBool", "bool", multi=True)
SFInt32 = _t("SFInt32", "int")
MFInt32 = _t("MFInt32", "int", multi=True)
SFFloat = _t("SFFloat", "float")
MFFloat = _t("MFFloat", "float", multi=True)
SFDouble = _t("SFDouble", "float")
MFDouble = _t("MFDouble", "float", multi=True)
SFTime = _t("SFTime", "float")
MFTime = _t("MFTime", "float", multi=True)
SFVec2f = _t("SFVec2f", "float", 2)
MFVec2f = _t("MFVec2f", "float", 2, True)
SFVec3f = _t("SFVec3f", "float", 3)
MFVec3f = _t("MFVec3f", "float", 3, True)
SFVec3d = _t("SFVec3d", "float", 3)
MFVec3d = _t("MFVec3d", "float", 3, True)
SFVec4f = _t("SFVec4f", "float", 4)
MFVec4f = _t("MFVec4f", "float", 4, True)
SFVec2d = _t("SFVec2d", "float", 2)
MFVec2d = _t("MFVec2d", "float", 2, True)
SFVec4d = _t("SFVec4d", "float", 4)
MFVec4d = _t("MFVec4d", "float", 4, True)
# Matrices (row-major as written); only prototype and Script fields use them.
SFMatrix3f = _t("SFMatrix3f", "float", 9)
MFMatrix3f = _t("MFMatrix3f", "float", 9, True)
SFMatrix3d = _t("SFMatrix3d", "float", 9)
MFMatrix3d = _t("MFMatrix3d", "float", 9, True)
SFMatrix4f = _t("SFMatrix4f", "float", 16)
MFMatrix4f = _t("MFMatrix4f", "float", 16, True)
SFMatrix4d = _t("SFMatrix4d", "float", 16)
MFMatrix4d = _t("MFMatrix4d", "float", 16, True)
SFColor = _t("SFColor", "float", 3)
MFColor = _t("MFColor", "float", 3, True)
SFColorRGBA = _t("SFColorRGBA", "float", 4)
MFColorRGBA = _t("MFColorRGBA", "float", 4, True)
SFRotation = _t("SFRotation", "float", 4)
MFRotation = _t("MFRotation", "float", 4, True)
SFString = _t("SFString", "string")
MFString = _t("MFString", "string", multi=True)
SFImage = _t("SFImage", "image")
SFNode = _t("SFNode", "node")
MFNode = _t("MFNode", "node", multi=True)

BY_NAME = {t.name: t for t in (
    SFBool, MFBool, SFInt32, MFInt32, SFFloat, MFFloat, SFDouble, MFDouble, SFTime, MFTime,
    SFVec2f, MFVec2f, SFVec3f, MFVec3f, SFVec3d, MFVec3d, SFVec4f, MFVec4f, SFVec2d, MFVec2d,
    SFVec4d, MFVec4d, SFMatrix3f, MFMatrix3f, SFMatrix3d, MFMatrix3d, SFMatrix4f, MFMatrix4f,
    SFMatrix4d, MFMatrix4d, SFColor, MFColor,
    SFColorRGBA, MFColorRGBA, SFRotation, MFRotation, SFString, MFString, SFImage,
    SFNode, MFNode)}

PI = math.pi
