"""The ctypes layouts of python/efds_samples.py equal the Rust layouts of shared-types.

The Rust side is the ``sample-layout`` binary of the tests crate (tests/src/bin/
sample-layout.rs): ``core::mem::offset_of!``, ``size_of`` and ``align_of`` of every field
and sample as the compiler laid them out, with the iceoryx2 type names, the service
table and the codes. Its path: ``$EFDS_SAMPLE_LAYOUT``, else ``sample-layout`` in
``$CARGO_TARGET_DIR/ci`` or ``target/ci`` of the repository (``cargo build --profile ci
-p efds-system-tests --bin sample-layout``).

Run: ``python3 -m unittest discover -s python/tests -v`` from the repository root (the
README's ``cargo test`` runs it too, tests/tests/python_layout.rs). Needs no iceoryx2.
"""

import ctypes
import json
import os
import subprocess
import sys
import unittest
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python"))

import efds_samples as efds  # noqa: E402


def layout_binary() -> Path:
    """Where the ``sample-layout`` binary is."""
    explicit = os.environ.get("EFDS_SAMPLE_LAYOUT")
    if explicit:
        return Path(explicit)
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    if not target.is_absolute():
        target = REPO / target
    return target / "ci" / "sample-layout"


def rust_layout() -> dict:
    """The JSON the binary prints."""
    binary = layout_binary()
    if not binary.exists():
        if os.environ.get("EFDS_SAMPLE_LAYOUT"):
            raise FileNotFoundError(f"EFDS_SAMPLE_LAYOUT={binary} does not exist")
        raise unittest.SkipTest(
            f"{binary} does not exist: build it with `cargo build --profile ci -p "
            "efds-system-tests --bin sample-layout` or set EFDS_SAMPLE_LAYOUT"
        )
    output = subprocess.run(
        [str(binary)], check=True, capture_output=True, text=True, timeout=60
    )
    return json.loads(output.stdout)


class LayoutTest(unittest.TestCase):
    """Every size, alignment, offset and field size, every type name, every service."""

    @classmethod
    def setUpClass(cls) -> None:
        cls.rust = rust_layout()

    def test_every_rust_sample_has_a_python_layout_and_back(self) -> None:
        python_names = {t.type_name() for t in efds.LAYOUTS}
        rust_names = set(self.rust["samples"])
        self.assertEqual(python_names, rust_names)
        self.assertEqual(len(python_names), len(efds.LAYOUTS), "type names are unique")

    def test_class_names_and_type_names_are_those_of_rust(self) -> None:
        for layout in efds.LAYOUTS:
            with self.subTest(layout=layout.__name__):
                rust = self.rust["samples"][layout.type_name()]
                self.assertEqual(layout.__name__, rust["rust_name"])
                # iceoryx2's Python binding takes the type name from this very method
                # (iceoryx2/type_name.py: `if hasattr(t, "type_name"): return t.type_name()`).
                self.assertEqual(layout.type_name(), layout._type_name_)

    def test_sizes_alignments_and_offsets_equal_the_rust_layouts(self) -> None:
        checked = 0
        for layout in efds.LAYOUTS:
            rust = self.rust["samples"][layout.type_name()]
            with self.subTest(layout=layout.__name__):
                self.assertEqual(ctypes.sizeof(layout), rust["size"], "size")
                self.assertEqual(ctypes.alignment(layout), rust["align"], "alignment")
                names = [field[0] for field in layout._fields_]
                # Same fields; in the same order (the order of the Rust offsets).
                rust_order = sorted(rust["fields"], key=lambda n: rust["fields"][n])
                self.assertEqual(names, rust_order, "fields and their order")
                for name in names:
                    descriptor = getattr(layout, name)
                    self.assertEqual(
                        descriptor.offset, rust["fields"][name], f"offset of {name}"
                    )
                    self.assertEqual(
                        descriptor.size, rust["field_sizes"][name], f"size of {name}"
                    )
                    checked += 1
        self.assertGreater(checked, 100)

    def test_samples_start_with_the_header_and_carry_their_version(self) -> None:
        for sample in efds.SAMPLES:
            with self.subTest(sample=sample.__name__):
                self.assertEqual(sample._fields_[0], ("header", efds.SampleHeader))
                self.assertTrue(
                    sample.type_name().endswith(f".v{sample.LAYOUT_VERSION}"),
                    "the type name carries the layout version",
                )
                self.assertIn(sample.SERVICE, efds.ALL_SERVICES)
        self.assertEqual(ctypes.sizeof(efds.SampleHeader), 48)

    def test_the_service_table_equals_the_rust_one(self) -> None:
        python = {spec.name: spec for spec in efds.ALL_SERVICES}
        self.assertEqual(set(python), set(self.rust["services"]))
        for name, rust in self.rust["services"].items():
            with self.subTest(service=name):
                spec = python[name]
                for key, value in rust.items():
                    self.assertEqual(getattr(spec, key), value, key)
        self.assertEqual(
            efds.VEHICLE_MOTION_EXTERNAL.full_name("efds/test1/"),
            "efds/test1/vehicle_motion_external",
        )

    def test_constants_and_codes_equal_the_rust_ones(self) -> None:
        for name, value in self.rust["constants"].items():
            with self.subTest(constant=name):
                self.assertEqual(getattr(efds, name), value)
        self.assertEqual(efds.CODES, self.rust["codes"])
        self.assertEqual(efds.BUTTONS, self.rust["buttons"])

    def test_a_sample_round_trips_through_bytes(self) -> None:
        motion = efds.VehicleMotion()
        motion.header.tick = 7
        motion.specific_force_head_m_s2[2] = efds.GRAVITY_M_S2
        motion.standstill = 1
        raw = bytes(motion)
        self.assertEqual(len(raw), 216)
        # The header's tick is the first u64, f_z the 3rd f64 after the header and t_s.
        self.assertEqual(int.from_bytes(raw[0:8], "little"), 7)
        copy = efds.VehicleMotion.from_buffer_copy(raw)
        self.assertEqual(copy.specific_force_head_m_s2[2], 9.81)
        self.assertEqual(copy.to_dict()["standstill"], 1)


if __name__ == "__main__":
    unittest.main()
