"""Distributed.Representation: the RTE Volume representation rendered by several ranks equals
the one-rank frame. Runs representation_run.py with pvbatch on 1 rank, mpirun -np 2 and 4
pvbatch, and pvpython connected to `mpirun -np 2 pvserver`, and compares each run's screenshots
(four views: perspective, azimuth, parallel projection, grey background) with the one-rank run's:
max absolute difference per channel at most MAX_DIFF grey levels. The one-rank frame itself is
checked against RTE Volume Render at the same camera (the same renderer: 0 expected). Each rank
renders its slab, the partial images are composited in float before the tone mapping, rank 0
draws the frame (vtkRTEVolumeMapper). Runs under one X server (xvfb-run around this driver:
ctest does it). Run with /usr/bin/python3.
"""
import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish  # noqa: E402

MAX_DIFF = 1  # grey levels
VIEWS = ["perspective", "azimuth", "parallel", "grey"]

ap = argparse.ArgumentParser()
ap.add_argument("--plugin", required=True)
ap.add_argument("--pvbatch", default="pvbatch")
ap.add_argument("--pvserver", default="pvserver")
ap.add_argument("--pvpython", default="pvpython")
ap.add_argument("--mpiexec", default="mpiexec")
ap.add_argument("--work", default=".")
args = ap.parse_args()
here = os.path.dirname(os.path.abspath(__file__))
script = os.path.join(here, "representation_run.py")
work = os.path.join(os.path.abspath(args.work), "representation_dist")
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1")


X_FAILURE = "bad X server connection"  # Xvfb refusing a connection: seen under load, not the test's
# ParaView probes every rank's display when a view is made (XOpenDisplay and an OpenGL window);
# when Xvfb refuses one rank that probe under load, ParaView 5.11 renders on rank 0 alone and
# its IceT pass waits for the other ranks forever (seen in CI; a plain Sphere does the same).
# The runs skip the probe: a rank that cannot connect then stops with X_FAILURE (run again).
NO_PROBE = "--disable-xdisplay-test"
RUN_TIMEOUT = 240  # s; a run takes 5-10 s here, about 25 s under CI's load


def run(cmd, label, attempts=3):
    """Run `cmd`; again (up to `attempts` times) when a process could not connect to the X
    server, which Xvfb does now and then under load, or when it did not end in RUN_TIMEOUT
    (printed)."""
    for attempt in range(attempts):
        t = time.time()
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                             start_new_session=True)
        try:
            out, err = p.communicate(timeout=RUN_TIMEOUT)
        except subprocess.TimeoutExpired:
            os.killpg(os.getpgid(p.pid), signal.SIGKILL)
            out, err = p.communicate()
            print("%s: did not end in %d s (killed)" % (label, RUN_TIMEOUT))
            print(out[-3000:])
            print(err[-3000:])
            if attempt + 1 < attempts:
                print("%s: running it again" % label)
                continue
            return -1
        print("%s: exit %d in %.1f s" % (label, p.returncode, time.time() - t))
        if p.returncode != 0 and X_FAILURE in out + err and attempt + 1 < attempts:
            print("%s: a process could not connect to the X server: running it again" % label)
            continue
        if p.returncode != 0:
            print(out[-3000:])
            print(err[-3000:])
        return p.returncode


def pvbatch_run(ranks):
    out = os.path.join(work, "np%d" % ranks)
    cmd = [args.pvbatch, NO_PROBE, script, "--plugin", args.plugin, "--out", out]
    if ranks > 1:
        cmd = [args.mpiexec, "--oversubscribe", "-np", str(ranks)] + cmd
    return out if run(cmd, "pvbatch on %d rank(s)" % ranks) == 0 else None


def pvserver_run(ranks, attempts=3):
    for attempt in range(attempts):
        with socket.socket() as s:
            s.bind(("localhost", 0))
            port = s.getsockname()[1]
        server = subprocess.Popen(
            [args.mpiexec, "--oversubscribe", "-np", str(ranks), args.pvserver, NO_PROBE,
             "--server-port=%d" % port],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True)
        out = os.path.join(work, "pvserver%d" % ranks)
        rc, log = 1, ""
        try:
            started, line = time.time(), ""
            while "Accepting connection" not in line:
                line = server.stdout.readline()
                log += line
                if (not line and server.poll() is not None) or time.time() - started > 120:
                    print("pvserver did not start")
                    break
            else:
                rc = run([args.pvpython, script, "--plugin", args.plugin, "--out", out, "--port", str(port)],
                         "pvpython client of a %d-rank pvserver" % ranks, attempts=1)
        finally:
            os.killpg(os.getpgid(server.pid), signal.SIGTERM)
            try:
                log += server.communicate(timeout=30)[0] or ""
            except subprocess.TimeoutExpired:
                os.killpg(os.getpgid(server.pid), signal.SIGKILL)
                log += server.communicate()[0] or ""
        if rc == 0:
            return out
        if X_FAILURE in log and attempt + 1 < attempts:
            print("pvserver: a rank could not connect to the X server: a new session")
            continue
        print(log[-3000:])
        return None


def read_png(path):
    # the PNGs are read by pvpython (numpy + VTK there), through a small helper
    p = subprocess.run([args.pvpython, "-c", (
        "import sys, numpy as np\n"
        "from vtkmodules.vtkIOImage import vtkPNGReader\n"
        "from vtkmodules.util.numpy_support import vtk_to_numpy\n"
        "r = vtkPNGReader(); r.SetFileName(sys.argv[1]); r.Update(); i = r.GetOutput()\n"
        "w, h, _ = i.GetDimensions()\n"
        "np.save(sys.argv[2], vtk_to_numpy(i.GetPointData().GetScalars()).reshape(h, w, -1)[..., :3])\n"),
        path, path + ".npy"], capture_output=True, text=True, env=env)
    return path + ".npy" if p.returncode == 0 else None


def compare(a, b):
    """max abs difference of two saved arrays, computed by pvpython (Debian's python3 may lack numpy)"""
    p = subprocess.run([args.pvpython, "-c", (
        "import sys, numpy as np\n"
        "a = np.load(sys.argv[1]).astype(int); b = np.load(sys.argv[2]).astype(int)\n"
        "print(int(np.abs(a - b).max()) if a.shape == b.shape else 10**6, float((a > 10).any(axis=2).mean()))\n"),
        a, b], capture_output=True, text=True, env=env)
    if p.returncode != 0:
        return 10 ** 6, 0.0
    d, lit = p.stdout.split()
    return int(d), float(lit)


one = pvbatch_run(1)
check(one is not None, "pvbatch on 1 rank ran", "yes" if one else "no", "yes")
if one is None:
    finish()
frames = {v: read_png(os.path.join(one, v + ".png")) for v in VIEWS}
d, lit = compare(frames["azimuth"], os.path.join(one, "volume_render_azimuth.npy"))
check(d <= MAX_DIFF and lit > 0.05, "1 rank: the representation's frame against RTE Volume Render at "
      "that camera (max abs difference, grey levels; lit fraction %.2f)" % lit, d, MAX_DIFF)
for label, out, ranks in (("mpirun -np 2 pvbatch", pvbatch_run(2), 2),
                          ("mpirun -np 4 pvbatch", pvbatch_run(4), 4),
                          ("pvserver -np 2", pvserver_run(2), 2)):
    check(out is not None, "%s ran" % label, "yes" if out else "no", "yes")
    if out is None:
        continue
    with open(os.path.join(out, "run.json")) as f:
        info = json.load(f)
    check(info["ranks"] == ranks, "%s: FCCIteration ran on that many ranks" % label, info["ranks"], ranks)
    for v in VIEWS:
        d, lit = compare(read_png(os.path.join(out, v + ".png")), frames[v])
        check(d <= MAX_DIFF and lit > 0.05, "%s, %s view: frame against the 1-rank frame "
              "(max abs difference, grey levels; lit fraction %.2f)" % (label, v, lit), d, MAX_DIFF)
finish()
