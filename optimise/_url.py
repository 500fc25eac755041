"""Storage URLs: checked before use, and never shown with their credentials.

:func:`check_storage` refuses a malformed database URL with one line naming the option or key
it came from (``--storage`` or ``optimise.storage``) and what is wrong, before any connection
is tried. :func:`display_storage` and :func:`mask_text` are what may be printed or saved: every
credential (``user:password@``, ``?password=``, ``?passfile=``, ...) replaced by ``***``, by
:func:`sweeps.config.strip_secrets`, and in a free text (a driver's error message) also every
occurrence of the URL's secrets themselves, encoded or decoded.
"""

from __future__ import annotations

import ipaddress
import re
from collections.abc import Callable

from groovewear.sweeps.config import mask_secrets, strip_secrets
from groovewear.sweeps.errors import ConfigError

_URL = re.compile(r"(?P<scheme>[A-Za-z][A-Za-z0-9+.\-]*)://(?P<rest>.*)", re.DOTALL)
_USERINFO = re.compile(r"[^:/]*:.*@|[^:/@]*@", re.DOTALL)


def is_url(storage: str) -> bool:
    return "://" in storage


def display_storage(storage: str) -> str:
    """The storage as it may be printed or saved: every credential replaced by ***."""
    return strip_secrets({"s": storage})["s"]


def mask_text(text: str, storage: str) -> str:
    """A text (an error message) with the storage's credentials masked
    (:func:`sweeps.config.mask_secrets`)."""
    return mask_secrets(text, [storage])


def check_storage(storage: str, label: str) -> None:
    """Refuse a malformed database URL (a journal path is not checked here).

    Parameters
    ----------
    storage : the URL as given
    label : where it came from, for the message (``--storage`` or ``<config>: optimise.storage``)

    Raises
    ------
    ConfigError
        One line: ``"--storage postgresql://u:***@h:abc/db: port 'abc' is not a number between
        1 and 65535"``.
    """
    if not is_url(storage):
        return
    shown = display_storage(storage)

    def fail(what: str) -> ConfigError:
        return ConfigError(f"{label} {shown}: {what}")

    m = _URL.fullmatch(storage)
    if m is None:
        raise fail("not a database URL (dialect[+driver]://[user[:password]@]host[:port]/name)")
    scheme = m.group("scheme")
    if any(c.isspace() for c in storage):
        raise fail("contains white space (percent-encode it: %20)")
    dialect = scheme.split("+", 1)[0].lower()
    rest = m.group("rest")
    if dialect == "sqlite":
        if rest and not rest.startswith("/"):
            raise fail("a SQLite URL is sqlite:///relative/path.db or sqlite:////absolute/path.db")
    else:
        _check_host_port(_authority(rest), fail)
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError

    try:
        # "postgres://" (no longer a SQLAlchemy name) is read as postgresql (open_storage)
        url = make_url(re.sub(r"^postgres(?=[+:])", "postgresql", storage))
        url.get_dialect()
    except NoSuchModuleError:
        raise fail(
            f"unknown database {scheme!r}; allowed: sqlite, postgresql, mysql (each with an "
            "optional +driver), or a journal file path"
        ) from None
    except (ArgumentError, ValueError) as exc:
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise fail(mask_text(text, storage)) from None


def _authority(rest: str) -> str:
    """``host[:port]`` of the part after ``scheme://`` (the user part cut off the way
    strip_secrets masks it, so that no piece of a password reaches a message)."""
    userinfo = _USERINFO.match(rest)
    if userinfo is not None:
        rest = rest[userinfo.end() :]
    return re.split(r"[/?]", rest, maxsplit=1)[0]


def _check_host_port(authority: str, fail: Callable[[str], ConfigError]) -> None:
    if authority.startswith("["):
        close = authority.find("]")
        if close < 0:
            raise fail(f"IPv6 host {authority!r} has no closing ']' (write [::1]:5432)")
        address = authority[1:close]
        try:
            ipaddress.IPv6Address(address.split("%", 1)[0])
        except ValueError:
            raise fail(f"{address!r} in brackets is not an IPv6 address") from None
        after = authority[close + 1 :]
        if after and not after.startswith(":"):
            raise fail(f"{after!r} after the IPv6 host: expected ':port' or nothing")
        port = after[1:] or None
    else:
        host, colon, port_text = authority.partition(":")
        if ":" in port_text:
            raise fail(f"host {authority!r}: an IPv6 address must be in brackets ([::1]:5432)")
        if "]" in host:
            raise fail(f"host {host!r} has a ']' without its '['")
        port = port_text or None  # 'host:' is no port, as in SQLAlchemy
    if port is not None and not (port.isdigit() and 1 <= int(port) <= 65535):
        raise fail(f"port {port!r} is not a number between 1 and 65535")
