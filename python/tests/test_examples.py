"""python/examples/pose_graph.py end to end (g2o in, solved objective and a PNG out)."""
import pathlib
import subprocess
import sys

from conftest import require_data

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "pose_graph.py"


def test_pose_graph_example(tmp_path):
    g2o = require_data("posegraph/CSAIL.g2o")
    png, out = tmp_path / "csail.png", tmp_path / "csail_out.g2o"
    run = subprocess.run([sys.executable, str(EXAMPLE), str(g2o), "--init", "chordal", "--plot", str(png),
                          "--output", str(out)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    line = next(l for l in run.stdout.splitlines() if l.startswith("objective: "))
    # SE-Sync's certified optimum for CSAIL: 3.170e1 (IJRR 2019, Table 1)
    assert abs(float(line.split()[1]) - 31.70) < 0.006
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    assert out.read_text().count("EDGE_SE2") == 1172
