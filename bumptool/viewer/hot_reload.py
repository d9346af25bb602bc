"""Shader hot reload: a background thread watches technique shader files, the frame recompiles.

:class:`ShaderWatcher` runs ``watchfiles`` in a daemon thread that only records which watched
files changed; :class:`HotReload` takes those at the start of a frame (on the GL thread) and
asks the renderer to recompile every technique in use built from one of them. A compile error
keeps the last good program drawing; its whole ``file:line`` log goes to stderr and on screen.

``BUMPTOOL_WATCH_READY=PATH``: once the watcher is watching, the viewer writes PATH (the list of
watched files), so a test or a script edits a shader only after it can be seen.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections import deque
from collections.abc import Iterable
from pathlib import Path
from typing import Any

READY_ENV = "BUMPTOOL_WATCH_READY"
ERROR_NOTICE_SECONDS = 30.0  # a compile error stays on screen this long (or until the next reload)


class ShaderWatcher:
    """Watches ``files`` (through their folders, so editors that replace a file are seen) from a
    daemon thread; :meth:`take` returns and clears the files changed since the last call."""

    def __init__(self, files: Iterable[Path]):
        self.files = frozenset(Path(f).resolve() for f in files)
        self.folders = sorted({f.parent for f in self.files})
        self.ready = threading.Event()  # set once the watch is in place
        self.error: str | None = None  # why watching stopped, if it did
        self._changed: set[Path] = set()
        self._lock = threading.Lock()
        self._signal = threading.Event()  # set when something changed (for wait())
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bumptool-shader-watch", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            from watchfiles import watch

            files = self.files
            for changes in watch(
                *self.folders,
                watch_filter=lambda change, path: Path(path) in files,
                debounce=50,
                step=20,
                rust_timeout=100,
                yield_on_timeout=True,  # the first (empty) yield says the watch is in place
                stop_event=self._stop,
                recursive=False,
                raise_interrupt=False,
            ):
                self.ready.set()
                if changes:
                    with self._lock:
                        self._changed.update(Path(path) for _, path in changes)
                    self._signal.set()
        except Exception as error:  # noqa: BLE001 - a watcher failure must not stop the viewer
            self.error = f"shader watching stopped: {error}"
            self.ready.set()
            self._signal.set()

    def take(self) -> set[Path]:
        """The watched files changed since the last call (and forget them)."""
        with self._lock:
            changed, self._changed = self._changed, set()
            self._signal.clear()
        return changed

    def wait(self, timeout: float) -> bool:
        """Block until a watched file changes (True) or ``timeout`` seconds pass (False)."""
        return self._signal.wait(timeout)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


class HotReload:
    """The viewer's side: which techniques to watch, recompiling them, and reporting."""

    def __init__(self, viewer: Any, watch: bool = True):
        self.viewer = viewer
        self.enabled = watch
        self.watcher: ShaderWatcher | None = None
        self.reloads = 0  # successful recompiles
        self.failures = 0  # recompiles that failed (the last good program kept drawing)
        self.errors: deque[dict[str, str]] = deque(maxlen=8)  # the last few failures: technique, log
        self.pending: set[Path] = set()
        if watch:
            self._start()

    @property
    def renderer(self):
        return self.viewer.scene.renderer

    def watched_files(self) -> set[Path]:
        """Every shader file (stage files and the whole include chain) of every registered
        technique: any of them can be picked in the viewer at any time."""
        files: set[Path] = set()
        for name in self.renderer.technique_names():
            files |= self.renderer.technique_files(name)
        return files

    def _start(self) -> None:
        files = self.watched_files()
        if self.watcher is not None and self.watcher.files == frozenset(files):
            return
        if self.watcher is not None:
            self.watcher.stop()
        self.watcher = ShaderWatcher(files)
        ready = os.environ.get(READY_ENV)
        if ready:
            self.watcher.ready.wait(10.0)
            Path(ready).write_text("\n".join(sorted(map(str, self.watcher.files))) + "\n", encoding="utf-8")

    def wait_for_change(self, timeout: float) -> bool:
        """Block (a scripted ``wait_reload`` event) until a watched file changes or ``timeout``."""
        if self.watcher is None:
            return False
        return self.watcher.wait(timeout)

    def poll(self) -> list[str]:
        """Recompile the techniques in use whose files changed; call once a frame on the GL
        thread. Returns the techniques recompiled successfully."""
        if self.watcher is None:
            return []
        changed = self.watcher.take()
        if self.watcher.error and self.watcher.error not in (e["log"] for e in self.errors):
            self._fail("", self.watcher.error)
        if not changed:
            return []
        names = [
            name for name in self.renderer.compiled_techniques()
            if self.renderer.technique_files(name) & changed
        ]
        done = self.reload(names)
        self._start()  # an edit may have changed the include chain
        return done

    def reload(self, names: Iterable[str] | None = None) -> list[str]:
        """Recompile ``names`` (default: every technique in use) now; see :meth:`poll`."""
        names = list(self.renderer.compiled_techniques() if names is None else names)
        done = []
        for name in names:
            started = time.perf_counter()
            log = self.renderer.reload(name)
            if log is not None:
                self._fail(name, log)
                continue
            self.reloads += 1
            done.append(name)
            self.viewer.scene._status.pop(name, None)  # asked again: usable now
            ms = (time.perf_counter() - started) * 1000.0
            self.viewer.report(f"reloaded technique {name!r} ({ms:.0f} ms)")
        return done

    def _fail(self, name: str, log: str) -> None:
        self.failures += 1
        self.errors.append({"technique": name, "log": log})
        text = f"hot reload of {name!r} failed; the last good program keeps drawing:\n{log}" if name else log
        print(text, file=sys.stderr, flush=True)
        self.viewer.gui.overlays.notify(text, ERROR_NOTICE_SECONDS)

    def state(self) -> dict[str, Any]:
        return {
            "hot_reload": {
                "watching": self.watcher is not None,
                "files": len(self.watcher.files) if self.watcher is not None else 0,
                "reloads": self.reloads,
                "failures": self.failures,
                "errors": list(self.errors),
            }
        }

    def close(self) -> None:
        if self.watcher is not None:
            self.watcher.stop()
            self.watcher = None
