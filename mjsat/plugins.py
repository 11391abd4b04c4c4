"""Controller plug-ins: how a controller's name becomes its factory.

A controller is named in a spec, a sweep file or ``--controller`` by

- one of mjsat's own names (:data:`BUILTIN`: ``none``, ``pd``,
  ``lyapunov``, ``deepc`` and the baselines ``lqg``, ``mpc``, ``spc``),
  declared as entry points of mjsat itself and found in this table when
  mjsat runs from an un-installed checkout; these names are reserved;
- a name registered by any installed distribution under the entry-point
  group :data:`GROUP` (``mjsat.controllers``), e.g. in its pyproject.toml::

      [project.entry-points."mjsat.controllers"]
      my-mpc = "my_package.control:make_mpc"

- or an import path ``package.module:factory`` (the module must be
  importable: installed, or on ``sys.path`` / ``PYTHONPATH``).

The target is a factory ``factory(context, config) -> Controller``
(:mod:`mjsat.control.protocol`) marked with :func:`controller_factory`,
which names its config dataclass.  Resolution imports the target; it is
cached per process.

Keys: a plug-in's identity (:attr:`Plugin.identity`: the import path, the
distribution it comes from and that distribution's version; for a module
that belongs to no distribution, the sha256 of its source file instead of
a version) is hashed into a spec's key, so results of two versions never
share one.  mjsat's own controllers are keyed by name and config alone, as
before (a change of their meaning bumps :data:`mjsat.spec.SCHEMA`).

Workers (a sweep's process pool or Ray tasks) resolve the name again from
the spec's JSON, so the plug-in must be importable there too: the pool's
workers inherit ``PYTHONPATH`` and the installed distributions, and so do
a local Ray cluster's; on a remote cluster install the plug-in on every
node, or connect first with ``ray.init(address=...,
runtime_env={"py_modules": [mjsat_dir, plugin_dir]})`` (``working_dir``
works too) and then run the sweep, which reuses that connection.  A worker
that resolves another version computes another key and refuses the episode.

This module imports nothing of mjsat but its errors: the spec layer uses it
and the factories it loads import the rest when they are called.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import importlib.metadata
import json
import sys
import threading
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from mjsat.errors import ParameterError, choice_error

#: The entry-point group of controller plug-ins.
GROUP = "mjsat.controllers"

#: mjsat's own controllers: the same targets as the entry points of its
#: pyproject.toml (tests/test_plugins.py checks both agree).
BUILTIN: dict[str, str] = {
    "none": "mjsat.control.builtin:none",
    "pd": "mjsat.control.builtin:pd",
    "lyapunov": "mjsat.control.builtin:lyapunov",
    "deepc": "mjsat.control.builtin:deepc",
    "lqg": "mjsat.control.lqg:factory",
    "mpc": "mjsat.control.mpc:factory",
    "spc": "mjsat.control.spc:factory",
}

#: How the import-path form is spelled (shown in error messages).
PATH_FORM = "package.module:factory"

#: Attributes :func:`controller_factory` sets on a factory.
CONFIG_ATTR = "mjsat_config"
USES_DATA_ATTR = "mjsat_uses_data"
IDENTITY_ATTR = "mjsat_identity"

F = TypeVar("F", bound=Callable[..., Any])


@dataclasses.dataclass(frozen=True)
class _NoConfig:
    """The config of a factory that declares none: no fields."""


def controller_factory(
    config: type | None = None,
    uses_data: bool = True,
    identity: Callable[[Any], Mapping[str, Any]] | None = None,
) -> Callable[[F], F]:
    """Mark ``factory(context, config) -> Controller`` as a controller
    plug-in.

    Args:
        config: Its config dataclass (frozen, with defaults for every
            field); a spec's config table is validated by it.  None: the
            factory takes no config fields.
        uses_data: Whether the factory may collect data
            (``context.collect``): then a spec's data spec is part of its
            key.  Declare False only for a factory that never collects.
        identity: ``identity(config) -> {name: JSON value}``, the versions
            of what the config names and the key must cover besides the
            config's own text (a trained policy it loads, say: see
            :func:`version_of`).  None: the config's fields alone.
    """
    if config is not None and not dataclasses.is_dataclass(config):
        raise TypeError(f"controller config {config!r} must be a dataclass type")

    def mark(factory: F) -> F:
        setattr(factory, CONFIG_ATTR, config or _NoConfig)
        setattr(factory, USES_DATA_ATTR, bool(uses_data))
        setattr(factory, IDENTITY_ATTR, identity)
        return factory

    return mark


@dataclasses.dataclass(frozen=True)
class Plugin:
    """A resolved controller.

    Attributes:
        name: The name as given (``lqg``, a registered name, or
            ``package.module:factory``).
        path: The factory's import path ``module:attribute``.
        factory: ``factory(context, config) -> Controller``.
        config_type: Its config dataclass.
        uses_data: Whether its spec's data spec is part of the key.
        distribution: The distribution the factory comes from (None for a
            module of no distribution).
        version: That distribution's version, or ``sha256:<16 hex>`` of
            the module's source for a module of no distribution.
        config_identity: The factory's ``identity(config)``, if it
            declared one (:func:`controller_factory`).
    """

    name: str
    path: str
    factory: Callable[..., Any]
    config_type: type
    uses_data: bool
    distribution: str | None
    version: str | None
    config_identity: Callable[[Any], Mapping[str, Any]] | None = None

    @property
    def builtin(self) -> bool:
        """One of mjsat's own controllers (keyed by name and config alone)."""
        return self.name in BUILTIN

    @property
    def identity(self) -> dict[str, Any]:
        """What a spec's key holds of the plug-in besides its config."""
        return {"path": self.path, "distribution": self.distribution, "version": self.version}

    def identity_of(self, config: Any) -> dict[str, Any]:
        """:attr:`identity`, with the factory's ``identity(config)`` under
        ``"config"`` when it declared one."""
        identity = self.identity
        if self.config_identity is not None:
            identity["config"] = dict(self.config_identity(config))
        return identity


_CACHE: dict[str, Plugin] = {}
_LOCK = threading.Lock()


def resolve(name: str) -> Plugin:
    """The plug-in ``name`` names, imported (cached per process).

    Raises:
        ParameterError: ``name`` is no built-in, registered name or import
            path (the message lists the valid names), or its target cannot
            be imported or is no marked factory (the message says why).
    """
    if not isinstance(name, str) or not name:
        raise choice_error("controller", name, known_names() + (PATH_FORM,))
    with _LOCK:
        plugin = _CACHE.get(name)
    if plugin is None:
        plugin = _load(name)
        with _LOCK:
            _CACHE[name] = plugin
    return plugin


def clear_cache() -> None:
    """Forget every resolved plug-in (after sys.path or the installed
    distributions changed)."""
    with _LOCK:
        _CACHE.clear()
    _entry_points.cache_clear()


def known_names() -> tuple[str, ...]:
    """mjsat's own names, then the registered ones (sorted)."""
    others = sorted(n for n in _entry_points() if n not in BUILTIN)
    return tuple(BUILTIN) + tuple(others)


@functools.lru_cache(maxsize=1)
def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    """The group's entry points by name (mjsat's own names excluded: reserved)."""
    found: dict[str, importlib.metadata.EntryPoint] = {}
    for ep in importlib.metadata.entry_points(group=GROUP):
        if ep.name not in BUILTIN:
            found.setdefault(ep.name, ep)
    return found


def _load(name: str) -> Plugin:
    """Import the target of ``name`` and check it is a marked factory."""
    if name in BUILTIN:
        path, dist = BUILTIN[name], _mjsat_distribution()
    elif name in _entry_points():
        ep = _entry_points()[name]
        path = ep.value
        dist = (ep.dist.name, ep.dist.version) if ep.dist is not None else None
    elif ":" in name:
        path, dist = name, None
    else:
        raise choice_error("controller", name, known_names() + (PATH_FORM,))
    factory = import_object(name, path)
    if dist is None:
        dist = _distribution_of(path.partition(":")[0])
    config = getattr(factory, CONFIG_ATTR, None)
    if config is None or not callable(factory):
        raise ParameterError(
            f"controller plug-in {name!r}: {path} is not a controller factory "
            "(decorate it with mjsat.control.protocol.controller_factory)"
        )
    return Plugin(
        name=name,
        path=path,
        factory=factory,
        config_type=config,
        uses_data=bool(getattr(factory, USES_DATA_ATTR, True)),
        distribution=dist[0] if dist else None,
        version=dist[1] if dist else _source_hash(path.partition(":")[0]),
        config_identity=getattr(factory, IDENTITY_ATTR, None),
    )


def import_object(name: str, path: str) -> Any:
    """The object at ``module:attribute`` (dotted attributes allowed)."""
    module_name, colon, attribute = path.partition(":")
    if not colon or not module_name or not attribute:
        raise ParameterError(
            f"controller plug-in {name!r}: {path!r} is not of the form {PATH_FORM}"
        )
    try:
        target: Any = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - any import failure is the plug-in's
        raise ParameterError(
            f"controller plug-in {name!r} cannot be imported: module {module_name!r}: "
            f"{type(exc).__name__}: {exc}"
        ) from None
    for part in attribute.split("."):
        try:
            target = getattr(target, part)
        except AttributeError:
            raise ParameterError(
                f"controller plug-in {name!r} cannot be imported: module {module_name!r} "
                f"has no attribute {attribute!r}"
            ) from None
    return target


def version_of(name: str, path: str) -> str | None:
    """The version of the object at ``module:attribute``, imported: its
    module's ``__version__`` when that is a string (a module that loads a
    file can name the file's hash there), else the version of the
    distribution that provides it, else ``sha256:<16 hex>`` of the module's
    source (None without one).  ``name`` is shown in errors."""
    import_object(name, path)
    module_name = path.partition(":")[0]
    declared = getattr(sys.modules[module_name], "__version__", None)
    if isinstance(declared, str):
        return declared
    dist = _distribution_of(module_name)
    return f"{dist[0]}=={dist[1]}" if dist else _source_hash(module_name)


def _mjsat_distribution() -> tuple[str, str] | None:
    try:
        return ("mjsat", importlib.metadata.version("mjsat"))
    except importlib.metadata.PackageNotFoundError:
        return None


def _distribution_of(module_name: str) -> tuple[str, str] | None:
    """(name, version) of the installed distribution that provides the
    top-level package of ``module_name``, or None."""
    top = module_name.partition(".")[0]
    names = importlib.metadata.packages_distributions().get(top, [])
    for dist_name in names:
        try:
            return (dist_name, importlib.metadata.version(dist_name))
        except importlib.metadata.PackageNotFoundError:
            continue
    return None


def _source_hash(module_name: str) -> str | None:
    """``sha256:<16 hex>`` of the module's source file (None without one)."""
    module = sys.modules.get(module_name)
    path = getattr(module, "__file__", None)
    if not path:
        return None
    with open(path, "rb") as handle:
        return "sha256:" + hashlib.sha256(handle.read()).hexdigest()[:16]


# -- configs -----------------------------------------------------------------------
def make_config(plugin: Plugin, table: Mapping[str, Any] | None = None) -> Any:
    """The plug-in's config from a table of fields (defaults for the rest);
    an unknown field is named with the valid ones (and a near miss)."""
    kind = plugin.config_type
    table = {} if table is None else table
    if not isinstance(table, Mapping):
        raise ParameterError(f"{plugin.name} config must be a table of fields, not {table!r}")
    if hasattr(kind, "from_dict"):
        return kind.from_dict(table)
    valid = tuple(f.name for f in dataclasses.fields(kind))
    for field in table:
        if field not in valid:
            raise choice_error(f"{plugin.name} config field", field, valid)
    try:
        return kind(**table)
    except ParameterError:
        raise
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{plugin.name} config {dict(table)!r}: {exc}") from None


def config_dict(config: Any) -> dict[str, Any]:
    """A config as plain JSON types (tuples become lists)."""
    if hasattr(config, "to_dict"):
        return config.to_dict()
    try:
        return json.loads(json.dumps(dataclasses.asdict(config), allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"config {config!r} is not plain JSON: {exc}") from None
