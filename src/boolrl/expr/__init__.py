"""The expression language over task names: parsing (:mod:`.parser`) and printing (:mod:`.format`).

Everything that names a skill uses this package's one name rule, :func:`is_valid_name` /
:func:`check_name`. (The parser's module is ``parser``, not ``parse``, so that the function
:func:`parse` exported here does not hide the module of the same name.)
"""

from . import format, parser
from .format import to_latex, to_text
from .parser import (
    MAX_DEPTH,
    MAX_TEXT_LENGTH,
    LogicError,
    ParseError,
    as_expr,
    check_name,
    expr_depth,
    is_valid_name,
    parse,
)

__all__ = parser.__all__ + format.__all__
