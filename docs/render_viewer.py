"""Screenshots of the Rerun viewer's tabs, rendered headless, for the README.

    python docs/render_viewer.py [--out docs/figures] [--seconds 60] [--rrd FILE.rrd]

Runs what ``gantry-twin demo`` records (the paper's three experiments with every
registered controller, and the identification campaign), writes each tab as a
recording of its own (the viewer opens a file on its first tab), opens each in
the Rerun viewer on a virtual screen and saves a PNG of it. Needs Debian's
``xvfb``, ``mesa-vulkan-drivers`` (Vulkan on the CPU: lavapipe) and
``imagemagick`` (``import``); Xvfb runs with ``-extension Composite``, which the
viewer needs to draw at all there. The viewer's window is 1920x1200, its
port listens on 127.0.0.1 only and its analytics are off (its own config folder,
as ``--spawn`` does). Each screenshot waits ``--seconds``: the software
rasteriser loads and draws the ballbar's 80 MB in about 50 s (at 15 s the plots
missed controllers). With ``--rrd`` it renders that recording alone
(``gantry-twin frf --all --rrd frf.rrd``: ``viewer_frf.png``).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

from gantry_twin.identification import comparison, run_campaign
from gantry_twin.identification.experiments import Bench
from gantry_twin.models import TABLE_I
from gantry_twin.twin import GantryTwin
from gantry_twin.twin.app.paper import run_experiments
from gantry_twin.twin.app.tables import identification_markdown
from gantry_twin.twin.viewing import write_recording
from gantry_twin.twin.viewing.recording import viewer_environment

DISPLAY = ":97"
WINDOW = "1920x1200"
SCREEN = "3840x2400x24"
"""Twice the window, which sits at the top left: Xvfb's pointer starts at the screen's
centre, the window's corner, where it hovers over no view (a tooltip would cover it)."""
LAVAPIPE = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json"


def _need(program: str, package: str) -> str:
    path = shutil.which(program)
    if path is None:
        sys.exit(f"render_viewer: {program} is missing (apt-get install {package})")
    return path


def _recordings(folder: pathlib.Path) -> list[tuple[str, pathlib.Path]]:
    """(tab name, .rrd) of every tab the demo's recording has."""
    runs = run_experiments(TABLE_I)
    tabs = []
    for scenario, by_controller in runs.items():
        path = folder / f"{scenario}.rrd"
        write_recording(path, list(by_controller.values()))
        tabs.append((scenario, path))
    campaign = run_campaign(Bench(GantryTwin(TABLE_I), TABLE_I.L_b, TABLE_I.L_h))
    table = identification_markdown(comparison(campaign, TABLE_I))
    path = folder / "identification.rrd"
    write_recording(path, [], campaign=campaign, table=table)
    tabs.append(("identification", path))
    return tabs


def _screenshot(viewer: str, recording: pathlib.Path, png: pathlib.Path, seconds: float,
                env: dict[str, str]) -> None:
    # --new: a viewer of its own, not the previous one handed the file over its port,
    # which it opens on 127.0.0.1 only (its default is every interface).
    process = subprocess.Popen([viewer, "--new", "--bind", "127.0.0.1", "--window-size",
                                WINDOW, str(recording.resolve())], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(seconds)  # the software rasteriser needs a while for the first frames
        if process.poll() is not None:
            sys.exit(f"render_viewer: the viewer exited (code {process.returncode})")
        subprocess.run([_need("import", "imagemagick"), "-window", "root", "-crop",
                        f"{WINDOW}+0+0", "-repage", f"{WINDOW}+0+0", str(png)],
                       env=env, check=True)
    finally:
        process.terminate()
        process.wait(timeout=10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/figures", help="folder for the PNG files")
    parser.add_argument("--seconds", type=float, default=60.0,
                        help="how long each tab renders before its screenshot")
    parser.add_argument("--rrd", help="render this recording only (viewer_STEM.png)")
    args = parser.parse_args()
    xvfb = _need("Xvfb", "xvfb")
    viewer = shutil.which("rerun", path=str(pathlib.Path(sys.executable).parent))
    if viewer is None or not pathlib.Path(LAVAPIPE).exists():
        sys.exit("render_viewer: needs rerun-sdk's viewer and mesa-vulkan-drivers")
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    screen = subprocess.Popen([xvfb, DISPLAY, "-screen", "0", SCREEN, "-extension", "Composite"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    env = {**viewer_environment(), "DISPLAY": DISPLAY, "VK_ICD_FILENAMES": LAVAPIPE,
           "XDG_RUNTIME_DIR": tempfile.mkdtemp(), "CI": "true"}
    try:
        time.sleep(2.0)
        with tempfile.TemporaryDirectory() as folder:
            given = [(pathlib.Path(args.rrd).stem, pathlib.Path(args.rrd))] if args.rrd else None
            for tab, recording in given or _recordings(pathlib.Path(folder)):
                png = out / f"viewer_{tab}.png"
                _screenshot(viewer, recording, png, args.seconds, env)
                print(f"wrote {png}")
    finally:
        screen.terminate()
        os.environ.pop("DISPLAY", None)


if __name__ == "__main__":
    main()
