"""Write the README's two pictures into docs/img/ from a run of the main job.

    .venv/bin/python scripts/make_readme_images.py                  # runs the main job first
    .venv/bin/python scripts/make_readme_images.py --run-dir out    # reuses out/push_recovery.*

- ``docs/img/push_recovery_plot.png``: the main job's Fig. 3(a) plot (``push_recovery.png``),
  scaled to ``--width`` pixels.
- ``docs/img/push_recovery_meshcat.jpg``: a frame of the Meshcat recording
  (``push_recovery.html``) at ``--time`` seconds, taken with headless Chromium (``apt-get
  install chromium`` if it is missing). The recording opens with the camera framing the robot
  (``systems/meshcat_recording.py``); the frame is that view, with the controls hidden.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
IMG = ROOT / "docs" / "img"
BROWSERS = ("chromium", "chromium-browser", "google-chrome")
# Run after the recording's commands have loaded: jump to the frame, hide the controls.
SEEK_SCRIPT = """
<script>
setTimeout(function () {
  viewer.animator.seek(%(time)r);
  viewer.gui.domElement.style.display = "none";
  viewer.set_dirty();
}, 1500);
</script>
"""


def run_main_job(out: Path) -> None:
    cmd = [sys.executable, str(ROOT / "examples" / "push_recovery.py"), "--out", str(out)]
    print("running", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, cwd=ROOT)


def scaled(image: Image.Image, width: int) -> Image.Image:
    height = round(image.height * width / image.width)
    return image.resize((width, height), Image.LANCZOS)


def write_plot(run_dir: Path, width: int) -> Path:
    target = IMG / "push_recovery_plot.png"
    image = scaled(Image.open(run_dir / "push_recovery.png").convert("RGB"), width)
    image.quantize(colors=64).save(target, optimize=True)  # a line plot: few colours
    return target


def write_frame(run_dir: Path, width: int, time: float) -> Path:
    browser = next((b for b in BROWSERS if shutil.which(b)), None)
    if browser is None:
        raise SystemExit("no Chromium found: apt-get update && apt-get install -y chromium")
    target = IMG / "push_recovery_meshcat.jpg"
    html = (run_dir / "push_recovery.html").read_text()
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "frame.html"
        page.write_text(html.replace("</body>", SEEK_SCRIPT % {"time": time} + "</body>", 1))
        shot = Path(tmp) / "frame.png"
        cmd = [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-unsafe-swiftshader",
            "--use-angle=swiftshader",
            "--hide-scrollbars",
            "--window-size=1200,800",
            "--virtual-time-budget=2500",  # virtual ms: the seek above runs at 1500
            f"--screenshot={shot}",
            page.as_uri(),
        ]
        subprocess.run(cmd, check=True, capture_output=True, timeout=1200)  # minutes under load
        scaled(Image.open(shot).convert("RGB"), width).save(target, quality=85, optimize=True)
    return target


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run-dir", type=Path, help="directory of an existing main-job run")
    p.add_argument("--time", type=float, default=6.35, help="recording time of the frame [s]")
    p.add_argument("--width", type=int, default=900, help="width of both pictures [px]")
    args = p.parse_args(argv)
    IMG.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = args.run_dir
        if run_dir is None:
            run_dir = Path(tmp)
            run_main_job(run_dir)
        for path in (write_plot(run_dir, args.width), write_frame(run_dir, args.width, args.time)):
            print(f"wrote {path.relative_to(ROOT)} ({path.stat().st_size // 1024} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
