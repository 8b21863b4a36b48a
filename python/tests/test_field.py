"""Fields: given as arrays, they equal the same field read from a file, and every analysis
on them equals the command line's on the file."""

import numpy as np
import pytest

import gridmap

H = 800.0


def chip(x, modes=6):
    """A chip's measured forces, pN: the ideal modes, distorted and not symmetric."""
    cols = [np.sin(2 * np.pi * u * x / H) * (1 + 0.2 * x / H) + 0.03 * np.cos(7 * x / H)
            for u in range(1, modes + 1)]
    return np.stack(cols, axis=1)


@pytest.fixture
def chip_file(tmp_path):
    x = np.linspace(0.0, H, 161)
    values = chip(x)
    path = tmp_path / "chip.csv"
    header = "x (um)," + ",".join(f"{u} (pN)" for u in range(1, values.shape[1] + 1))
    rows = [",".join(repr(float(v)) for v in [xi, *row]) for xi, row in zip(x, values)]
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path, x, values


def test_arrays_equal_the_file(chip_file):
    path, x, values = chip_file
    read = gridmap.Field.read(path)
    given = gridmap.Field.from_arrays(x, values, unit="pN")
    assert given == read
    assert read.modes == 6 and read.quantity == "force"
    assert (given.velocity_um_s(3) == read.velocity_um_s(3)).all()
    # In N, the base unit of a force, the same numbers 1e-12 are the same field, up to the
    # rounding of the factor: a field's values are divided by their peak in their own unit
    # (issue 29), so 1e-12 N and 1 pN may differ in the last bit, not in any verdict.
    in_n = gridmap.Field.from_arrays(x, values * 1e-12, quantity="force")
    for u in range(1, 7):
        ours, theirs = in_n.velocity_um_s(u), read.velocity_um_s(u)
        assert np.allclose(ours, theirs, rtol=1e-14, atol=1e-14 * np.abs(theirs).max())
        assert not np.allclose(ours * 1.01, theirs, rtol=1e-14, atol=1e-14 * np.abs(theirs).max())
    assert (gridmap.map(modes=6, spacing=10.0, field=in_n).classes
            == gridmap.map(modes=6, spacing=10.0, field=read).classes).all()
    # Negative controls: other values, or the same numbers as velocities, are other fields.
    assert gridmap.Field.from_arrays(x, values * 1.01, unit="pN") != read
    assert gridmap.Field.from_arrays(x, values, quantity="velocity") != read


def test_analyses_on_a_field_equal_the_cli(cli, chip_file):
    path, x, values = chip_file
    field = gridmap.Field.from_arrays(x, values, unit="pN")
    want = cli.json("--modes", "5", "--spacing", "10um", "--field", path)
    got = gridmap.map(modes=5, spacing=10.0, field=field)
    for name in gridmap.CLASS_NAMES:
        assert got.counts[name] == want[name]
    assert gridmap.map(modes=5, spacing=10.0, field=gridmap.Field.read(path)).counts == got.counts
    want = cli.json("sweep", "--particles", "2-3", "--modes", "2-5", "--samples", "300",
                    "--positions", "continuous", "--field", path, "--backend", "cpu")
    got = gridmap.sweep(particles=(2, 3), modes=(2, 5), samples=300, field=field, backend="cpu")
    assert got == want


def test_field_errors_name_the_keywords(tmp_path):
    x = np.linspace(0, H, 50)
    with pytest.raises(ValueError, match="strictly increasing"):
        gridmap.Field.from_arrays(x[::-1], chip(x))
    bare = tmp_path / "bare.csv"
    bare.write_text("\n".join(f"{a},{b}" for a, b in zip(x, chip(x)[:, 0])) + "\n")
    with pytest.raises(ValueError) as e:
        gridmap.Field.read(bare)
    assert "units=" in str(e.value) and "--" not in str(e.value)
    f = gridmap.Field.read(bare, units="x=um,value=um/s")
    with pytest.raises(ValueError, match="field"):
        gridmap.map(modes=3, field=f)  # the field has one mode
