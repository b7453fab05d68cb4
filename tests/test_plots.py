import pytest
from PIL import Image

from firmware_export.cli.main import main
from tests.conftest import EXAMPLES

#: Each of these tests takes over a second (left out by make test-fast).
pytestmark = pytest.mark.slow


def test_plot_writes_images_of_expected_size(tmp_path):
    out = tmp_path / "plots"
    assert main(["plot", str(EXAMPLES / "gaits" / "turn-on-the-spot.yaml"), "-o", str(out),
                 "--gif-frames", "24"]) == 0
    for name in ("joint_angles.png", "joint_speed.png", "foot_paths.png", "stability.png"):
        with Image.open(out / name) as im:
            assert im.format == "PNG" and im.size == (1200, 900)
            assert len(im.convert("L").getcolors(maxcolors=4096) or []) > 20  # not blank
    with Image.open(out / "walk.gif") as gif:
        assert gif.format == "GIF" and gif.size == (800, 400)
        assert gif.n_frames == 24


def test_gif_frames_beyond_plan_is_an_error(tmp_path, capsys):
    assert main(["plot", str(EXAMPLES / "gaits" / "tripod.yaml"), "-o", str(tmp_path / "p"),
                 "--gif-frames", "5000"]) == 2
    assert "--gif-frames" in capsys.readouterr().err
    assert not (tmp_path / "p").exists()
