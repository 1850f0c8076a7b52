#!/usr/bin/env python3
"""Tests of scripts/paper_study.sh, the driver of the paper study's sweeps.

    tests/paper_study_test.py GRANUDAMP_BINARY

A study longer than a session must keep what has finished: the script rewrites the export
each time a job finishes, not only when its sweep ends. A real two-job sweep (the quick
scene, a short job then a long one) runs under the real script; once the export holds the
short job's result, the whole process group is killed with SIGKILL, as a session that ends
kills it. The export must then hold the short job's stored result; run again on no store
(a new machine), the script must import it and resume the sweep with only the long job
left.

A study stopped on purpose (SIGTERM or SIGINT to the script alone, as `kill` or Ctrl-C
gives) must stop its sweep cleanly: the script passes the signal on, the sweep puts its
running job back in the queue, and nothing of the script's process group is left running.
"""
import contextlib
import json
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.join(HERE, "..")
sys.path.insert(0, os.path.join(TOP, "scripts"))
from accuracy_study import read_export  # noqa: E402

BINARY = None


def stored_results(export):
    """{duration_s: result record} of the jobs with a result in the export."""
    _, jobs, results = read_export(export)
    out = {}
    for _, job in jobs:
        if job["identity"] in results:
            duration = json.loads(job["scene_json"])["numerics"]["duration_s"]
            out[duration] = results[job["identity"]]
    return out


def write_two_job_study(tmp):
    """A two-job sweep on the quick scene in tmp/study; returns (study dir, export path)."""
    study = os.path.join(tmp, "study")
    os.makedirs(study)
    quick = os.path.abspath(os.path.join(TOP, "examples", "scenes", "quick.json"))
    # Job 0 (0.05 s of excitation, a 0.05 kg bed) takes seconds; job 1 (20 s of
    # excitation) hours: it is still running when job 0's export appears, so an
    # export written only at the end of the sweep could not hold job 0 by then.
    # Jobs run in the order of the axis (the queue claims by job index).
    sweep = {"name": "two-jobs", "scene": quick,
             "set": {"granules.mass_kg": 0.05, "numerics.settle_max_s": 0.02},
             "axes": [{"path": "numerics.duration_s", "values": [0.05, 20.0]}],
             "combine": "grid"}
    with open(os.path.join(study, "two-jobs.json"), "w") as f:
        json.dump(sweep, f)
    return study, os.path.join(study, "results", "paper.jsonl.gz")


def group_alive(pgid):
    """Whether any process of the process group pgid is still alive (not a zombie)."""
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        # fields[0] is the state, fields[2] the process group (proc(5)).
        if int(fields[2]) == pgid and fields[0] != "Z":
            return True
    return False


@contextlib.contextmanager
def paper_study(args, env, log_path):
    """Runs paper_study.sh with `args` in a process group of its own, its output in
    log_path; yields the process and the open log, and kills the group with SIGKILL on the
    way out if the script still runs, so that whatever fails, nothing of it outlives the
    test. The script starts with SIGINT at its default: a test runner started in the
    background of a non-interactive shell (as CI may be) passes SIGINT on ignored, and bash
    cannot trap a signal ignored on entry."""
    with open(log_path, "w+") as log:
        script = subprocess.Popen(["bash", os.path.join(TOP, "scripts", "paper_study.sh")] + args,
                                  env=env, stdout=log, stderr=subprocess.STDOUT,
                                  start_new_session=True,
                                  preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        try:
            yield script, log
        finally:
            try:
                os.killpg(script.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            script.wait()


class ExportAsJobsFinishTest(unittest.TestCase):
    def run_script_until(self, args, env, log_path, seen):
        """Runs paper_study.sh in its own process group until seen() is true, then kills
        the group with SIGKILL; returns seen()'s last value and the script's output."""
        with paper_study(args, env, log_path) as (script, log):
            # 300 s: the short job takes seconds even on a loaded machine, and the
            # progress line that triggers the export comes at most 5 s after it ends.
            deadline = time.monotonic() + 300
            value = None
            while time.monotonic() < deadline and script.poll() is None:
                value = seen()
                if value:
                    break
                time.sleep(0.5)
            log.seek(0)
            output = log.read()
            self.assertTrue(value, "not seen in time; the script said:\n" + output)
            self.assertIsNone(script.poll(), "the sweep ended: the long job was meant to be running")
        # SIGKILL reached the script; the group (the sweep with it) is gone.
        self.assertEqual(script.returncode, -signal.SIGKILL)
        return value, output

    def test_a_killed_study_keeps_its_finished_job_and_resumes_from_the_export(self):
        with tempfile.TemporaryDirectory() as tmp:
            study, export = write_two_job_study(tmp)
            db = os.path.join(tmp, "study.sqlite")
            env = dict(os.environ, GRANUDAMP=BINARY, THREADS="1", PAPER_STUDY_DIR=study)

            def finished_in_export():
                return stored_results(export) if os.path.exists(export) else {}

            done, _ = self.run_script_until(["two-jobs", db], env, os.path.join(tmp, "log1"),
                                            finished_in_export)
            # The export holds job 0's result, the one the store holds, and nothing of job 1.
            self.assertEqual(sorted(done), [0.05])
            with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
                [(stored,)] = con.execute("SELECT damping_effect_dB FROM results_view "
                                          "WHERE status = 'succeeded'").fetchall()
            self.assertEqual(json.loads(done[0.05]["result_json"])["damping_effect_dB"], stored)

            # A new machine: no store. The script imports the committed export, and the
            # sweep is the same sweep resumed: job 0 is already done, only job 1 runs.
            fresh = os.path.join(tmp, "fresh.sqlite")
            log2 = os.path.join(tmp, "log2")

            def resumed():
                with open(log2) as f:
                    return "2 jobs, 1 already succeeded (0 reused), 0 failed, 1 to run" in f.read()

            _, output = self.run_script_until(["two-jobs", fresh], env, log2, resumed)
            self.assertIn("imported 1 sweep(s), 2 job(s): 1 result(s) stored", output)


class StopOnSignalTest(unittest.TestCase):
    def stop_with(self, sig):
        with tempfile.TemporaryDirectory() as tmp:
            study, export = write_two_job_study(tmp)
            db = os.path.join(tmp, "study.sqlite")
            env = dict(os.environ, GRANUDAMP=BINARY, THREADS="1", PAPER_STUDY_DIR=study)
            with paper_study(["two-jobs", db], env, os.path.join(tmp, "log")) as (script, log):
                self.signal_while_job_1_runs(script, sig, db, export, log)

    def signal_while_job_1_runs(self, script, sig, db, export, log):
        # Until job 0 is in the export and job 1 has started (300 s, as above).
        deadline = time.monotonic() + 300
        running = False
        while time.monotonic() < deadline and script.poll() is None and not running:
            time.sleep(0.5)
            if os.path.exists(export) and stored_results(export):
                with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
                    running = con.execute("SELECT count(*) FROM jobs "
                                          "WHERE status = 'running'").fetchone()[0] == 1
        log.seek(0)
        self.assertTrue(running, "job 1 never ran; the script said:\n" + log.read())
        # The signal to the script alone, not to its group.
        script.send_signal(sig)
        # 60 s: the sweep stops its engine within a progress interval (5 s) and releases
        # the job; on a loaded machine a few times that.
        try:
            script.wait(timeout=60)
        except subprocess.TimeoutExpired:
            pass
        log.seek(0)
        output = log.read()
        self.assertIsNotNone(script.poll(), "the script did not stop; it said:\n" + output)
        # The script's status is the signal's (128 + its number), and it said why it stopped.
        self.assertEqual(script.returncode, 128 + sig, output)
        self.assertIn(f"paper_study.sh: {signal.Signals(sig).name}; stopping the sweep", output)
        # The sweep went with it: nothing of the group runs on (it would hold the store).
        deadline = time.monotonic() + 10
        while group_alive(script.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        self.assertFalse(group_alive(script.pid), output)
        # Job 1 is back in the queue, not left 'running' with a lease; job 0 is done.
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
            statuses = sorted(s for (s,) in con.execute("SELECT status FROM jobs"))
        self.assertEqual(statuses, ["queued", "succeeded"], output)
        self.assertEqual(sorted(stored_results(export)), [0.05])

    def test_sigterm_to_the_script_stops_the_sweep_and_requeues_its_job(self):
        self.stop_with(signal.SIGTERM)

    def test_sigint_to_the_script_stops_the_sweep_and_requeues_its_job(self):
        self.stop_with(signal.SIGINT)


if __name__ == "__main__":
    BINARY = os.path.abspath(sys.argv.pop(1))
    unittest.main()
