"""Fixtures for the relief plugin's tests: bumptool's (``bumptool_context``, ``bumptool_plugin``),
and the relief technique registered whether or not the distribution is installed."""

from __future__ import annotations

from pathlib import Path

import pytest


def pytest_configure(config):
    """bumptool's fixtures (``bumptool_context``, ``bumptool_plugin``). The scaffold's
    ``pytest_plugins = ["bumptool.testing"]`` does the same in a distribution of one's own; here
    bumptool's suite also collects this folder (``pytest .`` from its root), and pytest refuses
    ``pytest_plugins`` in a conftest below the root directory."""
    if not config.pluginmanager.has_plugin("bumptool.testing"):
        config.pluginmanager.import_plugin("bumptool.testing")


PLUGIN = Path(__file__).resolve().parents[1] / "src" / "bumptool_relief"


@pytest.fixture(autouse=True)
def _relief_registered(monkeypatch, tmp_path):
    """The relief technique, installed (``pip install -e``) or not: without the entry point the
    package folder is loaded as a plugin path. Derived normal maps are cached in tmp_path."""
    from importlib.metadata import entry_points

    monkeypatch.setenv("BUMPTOOL_CACHE", str(tmp_path / "cache"))
    if not any(ep.name == "relief" for ep in entry_points(group="bumptool")):
        from bumptool.testing import use_plugin

        with use_plugin(PLUGIN):
            yield
    else:
        yield
