"""Which releases of the libraries a run used, and one clear line when one cannot work.

``versions()`` is what ``fle --version`` prints and what a run's ``config.yaml`` records under
``versions:``; ``require`` turns a missing or too old library into an error the CLI prints as
one line (exit code 2), naming the package and the release needed.
"""

from __future__ import annotations

from importlib import metadata


class DependencyError(RuntimeError):
    """A library missing or too old for what was asked; the CLI prints it as one line."""


# The oldest releases the code works with, as pyproject.toml states them (its comments say why);
# the libraries whose absence would otherwise be a traceback at the first import.
MINIMUM = {"torch": "2.4", "pettingzoo": "1.24.3", "gymnasium": "1.0", "numpy": "1.24"}


def installed(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def _release(version: str) -> tuple[int, ...]:
    """``2.13.0+cpu`` -> (2, 13, 0); ``2.4.0rc1`` -> (2, 4), its release's numbers."""
    out = []
    for piece in version.split("+")[0].split("."):
        if not piece.isdigit():
            break
        out.append(int(piece))
    return tuple(out)


def check_libraries() -> None:
    """Every library the trainer imports, present and recent enough (before any of them is
    imported, so that a missing one is a line, not a traceback)."""
    for package in MINIMUM:
        require(package, "fle")


def require(package: str, why: str, extra: str = "") -> str:
    """The installed version of ``package``; a missing or too old one is a :class:`DependencyError`
    naming the release needed and the pip command that installs it."""
    need = MINIMUM.get(package)
    have = installed(package)
    spec = f"{package}{extra}>={need}" if need else f"{package}{extra}"
    if have is None:
        raise DependencyError(f"{why} needs {package}, which is not installed: pip install '{spec}'")
    if need and _release(have) < _release(need):
        raise DependencyError(f"{why} needs {package} >= {need}, this environment has {have}: pip install -U '{spec}'")
    return have


def missing_extra(package: str, extra: str, why: str) -> DependencyError:
    """A library of one of fle's optional extras that is not installed: the error names it and the
    extra's install command from a clone, the README's."""
    return DependencyError(f"{why} needs {package}, which is not installed: pip install -e '.[{extra}]'")


def versions(env_release: str | None = None) -> dict[str, str]:
    """The fle, torch, PettingZoo, Gymnasium and NumPy releases installed, and the release of the
    run's environment where it names one (``EnvSpec.release``: Multi-Walker v9 or v10)."""
    out = {p: installed(p) or "not installed" for p in ("fle", *MINIMUM)}
    if env_release is not None:
        out["env_release"] = env_release
    return out


def changed(recorded: dict[str, str], env_release: str | None = None) -> list[tuple[str, str, str]]:
    """(library, the release ``recorded``, the release installed) for each library whose release
    differs from a run's record (its config.yaml's ``versions:``); those it did not record are not
    compared."""
    now = versions(env_release)
    return [(name, was, now.get(name, "not installed")) for name, was in recorded.items()
            if now.get(name, "not installed") != was]
