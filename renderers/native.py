"""A backend that is a native binary reading the interchange (Embree, Vulkan): the shared
Python side of running it, so each such plugin only says where its binary is.

Jobs go to the binary as a job list (`--scene DIR --jobs FILE`, job_cli.h): one process, one
scene read and one device set-up for many jobs of a scene, each job's outcome read from the
binary's status line as it finishes. A job that carries its interchange (Job.interchange) is
rendered from that folder; only a job without one has its USD stage loaded here.

A backend whose set-up outlives a list (`serves_lists`: Vulkan's device and pipelines, ~1-2 s a
process on lavapipe) keeps its binary between lists (`--serve`, job_cli.h): the next list, of
any scene, goes to the same process, so a batch worker pays that set-up once, not once a chunk."""

from __future__ import annotations

import functools
import json
import os
import shutil
import subprocess
import tempfile
import threading
import weakref
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from core import interchange
from core.params import METHODS
from core.provenance import ROOT, git_revision

from .base import Job, Renderer, RenderError, RenderResult, scene_folder

STATUS_PREFIX = "visreuse-job "


@dataclass
class _ListServer:
    """A `--serve` binary between job lists: its command (binary and backend flags), process
    and standard error (read from where each list's part begins when the process ends)."""

    command: tuple
    process: subprocess.Popen
    stderr: IO[str]
    # Rendering a list: a second caller at once (a Dask worker's other thread) gets its own process.
    busy: bool = True


_SERVERS = threading.Lock()  # guards each plugin's _server


class NativeBinaryRenderer(Renderer):
    binary_name: str = ""  # e.g. "visreuse-embree", built under build/<name>/
    build_folder: str = ""
    env_override: str = ""  # an environment variable that may point at the binary
    supports_raw_ray_baseline = True  # render(raw_ray_baseline=True): --raw-ray-baseline
    methods = METHODS
    serves_lists = False  # keep the binary between job lists (--serve; see the module's text)
    _server: _ListServer | None = None

    def built_binary(self) -> Path:
        """Where the set-up builds it."""
        return ROOT / "build" / self.build_folder / self.binary_name

    def binary(self) -> Path:
        """The binary a render runs: the environment override, else the built one."""
        if self.env_override and os.environ.get(self.env_override):
            return Path(os.environ[self.env_override])
        return self.built_binary()

    @functools.lru_cache(maxsize=8)  # noqa: B019 (renderers are the registry's process-wide instances)
    def _probe(self) -> tuple[str, str]:
        exe = self.binary()
        if not exe.exists():
            return "", f"binary {exe} is missing (run `make setup` to build it)"
        try:
            p = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.SubprocessError) as e:
            return "", f"binary {exe} does not run: {e}"
        if p.returncode != 0:
            return "", f"binary {exe} --version failed: {(p.stderr or p.stdout).strip()}"
        return p.stdout.strip(), ""

    def version(self) -> str:
        return self._probe()[0] or "unavailable"

    def availability(self) -> tuple[bool, str]:
        v, why = self._probe()
        return (bool(v), why)

    def extra_arguments(self, job: Job) -> list[str]:
        return []

    def render(self, job: Job, raw_ray_baseline: bool = False) -> RenderResult:
        """raw_ray_baseline: also time a bare loop over the same shadow rays (benchmarks)."""
        for _, result in self.render_many([job], raw_ray_baseline=raw_ray_baseline):
            if isinstance(result, Exception):
                raise result
            return result
        raise RenderError(f"{self.name} {job.method} on {job.scene}: no result")

    def render_many(
        self, jobs: list[Job], raw_ray_baseline: bool = False
    ) -> Iterator[tuple[Job, RenderResult | Exception]]:
        """Jobs of any scenes; those of one scene (and resolution) go to one binary process."""
        groups: dict[tuple, list[Job]] = {}
        for job in jobs:
            where = job.interchange or (job.scene, tuple(job.resolution) if job.resolution else None)
            groups.setdefault((where, tuple(self.extra_arguments(job))), []).append(job)
        for group in groups.values():
            yield from self._render_scene(group, raw_ray_baseline)

    def _render_scene(self, jobs: list[Job], raw_ray_baseline: bool) -> Iterator[tuple[Job, RenderResult | Exception]]:
        checked = {}
        for i, job in enumerate(jobs):
            try:
                params = self.checked_params(job)
                scene_folder(job)  # a job without an interchange fails by its own name
                checked[str(i)] = (job, params)
            except Exception as e:  # noqa: BLE001 - this job's failure, reported as such
                yield job, e
        if not checked:
            return
        workdir = Path(tempfile.mkdtemp(prefix="visreuse-jobs-"))
        try:
            first = next(iter(checked.values()))[0]
            scene_dir = scene_folder(first)
            try:
                header = interchange.read_header(scene_dir)
            except Exception as e:  # noqa: BLE001 - the scene fails every job of it
                for job, _ in checked.values():
                    yield job, RenderError(f"{self.name} {job.method} on {job.scene}: {e}")
                return
            pending = dict(checked)
            while pending:  # a crash ends one job; the rest go to a fresh process
                yield from self._run_list(pending, scene_dir, header, workdir, raw_ray_baseline)
        finally:
            shutil.rmtree(workdir, ignore_errors=True)

    def _run_list(
        self, pending: dict, scene_dir: Path, header: dict, workdir: Path, raw_ray_baseline: bool
    ) -> Iterator[tuple[Job, RenderResult | Exception]]:
        """One binary process over the pending jobs; removes each from `pending` as it ends."""
        entries = [
            {
                "id": i,
                "method": job.method,
                "out": str(Path(job.out)),
                "seed": job.seed,
                "spp": job.spp,
                "frames": job.frames,
                "params": params,
                "raw_ray_baseline": raw_ray_baseline,
            }
            for i, (job, params) in pending.items()
        ]
        for job, _ in pending.values():
            Path(job.out).mkdir(parents=True, exist_ok=True)
        list_file = workdir / "jobs.json"
        list_file.write_text(json.dumps(entries))
        first = next(iter(pending.values()))[0]
        # --paced: the binary waits for our "next" after each job, so the job's recording (every
        # frame decoded and hashed, in the caller while this generator is suspended) runs while
        # nothing renders: beside the next job it shared the cores with the frames being timed
        # (their times 5-30% longer, measured 2026-12-21), and a kill still loses one job.
        command = (str(self.binary()), *self.extra_arguments(first))
        p, err, err_start = self._list_process(command, scene_dir, list_file)
        running, listed = None, False
        assert p.stdout is not None
        try:
            while line := p.stdout.readline():
                if not line.startswith(STATUS_PREFIX):
                    continue
                status = json.loads(line[len(STATUS_PREFIX) :])
                if status["status"] == "listed":  # a --serve binary done with the list, waiting
                    listed = True
                    break
                key = str(status.get("id"))
                if key not in pending:
                    continue
                if status["status"] == "started":
                    running = key
                    continue
                job, params = pending.pop(key)
                running = None
                if status["status"] == "ok":
                    yield job, self._finish(job, params, header)
                else:
                    yield (
                        job,
                        RenderError(f"{self.name} {job.method} on {job.scene}: {status.get('reason', 'failed')}"),
                    )
                if pending:  # the caller is done with this job: the binary may start the next
                    _send_line(p.stdin, "next")
        except BaseException:
            # The caller stopped (closed this generator) or was interrupted: the process goes now,
            # its current job unwanted, and is reaped here rather than by the garbage collector.
            self._drop_server(p)
            _send_line(p.stdin, None)
            if p.poll() is None:
                p.kill()
            _reap(p, err, err_start)
            raise
        if listed and not pending and self._release_server(p):
            return  # kept for the next list
        # Ended; or no longer the kept one, or it left jobs unreported: it goes (a binary still
        # waiting for its input stops).
        self._drop_server(p)
        _send_line(p.stdin, None)
        rc, message = _reap(p, err, err_start)
        if not pending:
            return
        ended = f"exit code {rc}" if rc >= 0 else f"killed by signal {-rc}"
        why = f"{message} ({ended})" if message else ended
        # The job that was running when the process ended is the one that ended it; without
        # one (a bad list or scene, or a wrapper that failed), every pending job fails with it.
        victims = [running] if running is not None else list(pending)
        for key in victims:
            job, _ = pending.pop(key)
            yield job, RenderError(f"{self.name} {job.method} on {job.scene}: {why}")

    def _list_process(self, command: tuple, scene_dir: Path, list_file: Path):
        """The process that renders this list, its standard error and where the list's part of
        it begins: the kept --serve binary of the same command, told the list on its input, or a
        new process given it on the command line."""
        with _SERVERS:
            server = self._server
            if server is not None and (server.command != command or server.process.poll() is not None):
                if not server.busy:  # dead, or another binary or flags now: the idle one ends
                    _send_line(server.process.stdin, None)
                    _reap(server.process, server.stderr)
                self._server = server = None
            if server is not None and not server.busy:
                server.busy = True
                start = server.stderr.seek(0, os.SEEK_END)
                _send_line(server.process.stdin, json.dumps({"scene": str(scene_dir), "jobs": str(list_file)}))
                return server.process, server.stderr, start
            keep = self.serves_lists and server is None  # a busy one stays the kept one
            cmd = [command[0], "--scene", str(scene_dir), "--jobs", str(list_file), "--paced"]
            cmd += ["--serve"] if keep else []
            # OpenMP threads that spin while waiting steal the core the batch's own Python needs
            # and inflate small frames' times ~5x on 2 cores (measured); sleep instead.
            env = {**os.environ, "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY", "passive")}
            err = tempfile.TemporaryFile("w+")
            p = subprocess.Popen(
                [*cmd, *command[1:]], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=err, text=True, env=env
            )
            if keep:
                self._server = _ListServer(command, p, err)
                weakref.finalize(self, _send_line, p.stdin, None)  # a plugin let go of ends its binary
        return p, err, 0

    def _drop_server(self, process: subprocess.Popen) -> None:
        """Forget the kept binary if it is this process (ended, or its list broke off)."""
        with _SERVERS:
            if self._server is not None and self._server.process is process:
                self._server = None

    def _release_server(self, process: subprocess.Popen) -> bool:
        """The kept binary, if it is this process, done with its list: free for the next."""
        with _SERVERS:
            if self._server is not None and self._server.process is process:
                self._server.busy = False
                return True
            return False

    def _instancing_notes(self, header: dict, record: dict) -> list[dict]:
        """render.json's note when this backend expands the scene's instance tables."""
        from core.instances import copies_note, header_tables

        note = None if self.instancing == "instanced" else copies_note(self.name, header_tables(header))
        return [note] if note else []

    def _finish(self, job: Job, params: dict, header: dict) -> RenderResult:
        out = Path(job.out)
        record_path = out / "render.json"
        try:
            record = json.loads(record_path.read_text())
        except (OSError, ValueError) as e:
            return RenderError(f"{self.name} {job.method} on {job.scene}: render.json unreadable: {e}")
        record.update(
            params=params,
            job=job.to_json(),
            scene=str(job.scene),
            git_revision=git_revision(),
            scene_hash=header["scene_hash"],
            approximations=header.get("approximations", []) + self._instancing_notes(header, record),
        )
        record_path.write_text(json.dumps(record, indent=1))
        return RenderResult(out, [out / f for f in record["frame_files"]], record)


def _reap(process: subprocess.Popen, err: IO[str], err_start: int = 0) -> tuple[int, str]:
    """A list's process that is ending (its input closed, or killed): waited for, and its exit
    code and its standard error from err_start (its list's part) read; its output pipe and that
    file closed."""
    rc = process.wait()
    err.seek(err_start)
    message = err.read().strip()
    if process.stdout is not None:
        process.stdout.close()
    err.close()
    return rc, message


def _send_line(pipe, line: str | None) -> None:
    """A line to a job list's --paced binary (None: close its input). A binary that has already
    ended (crashed, or a wrapper that does not read its input) is told nothing: its exit is
    reported from its status lines and exit code."""
    try:
        if line is None:
            pipe.close()
        else:
            pipe.write(line + "\n")
            pipe.flush()
    except (BrokenPipeError, OSError, ValueError):
        pass
