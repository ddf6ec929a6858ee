"""Writes the IES LM-63 files of this folder from the formulas below (no freely licensed measured
files were at hand, so the project makes its own). Run: python scenes/ies/make_ies.py

Angles in degrees: gamma from the nadir (the light's axis), C about it (type C, see phongcl.ies).
  narrow_spot.ies      I = 1200 cos^40(gamma), gamma <= 90; one plane (rotationally symmetric);
                       vertical 0..30 step 0.5 then 30..90 step 2.5 (uneven on purpose).
                       Beam angle 2 acos(0.5^(1/40)) = 21.4 deg, field 2 acos(0.1^(1/40)) = 38.6 deg.
  oval_flood.ies       I = 600 cos^a(C)(gamma), a(C) = 4 cos^2 C + 30 sin^2 C; 0-90 (quadrant symmetric),
                       vertical 0..90 step 2.5, horizontal 0..90 step 10: a wide beam in the C0-C180
                       plane (beam 65.5 deg), a narrow one in C90-C270 (24.6 deg).
  asymmetric_wash.ies  I = 300 cos^2(gamma) (1 + 0.8 sin(gamma) cos C) for gamma <= 90, and an uplight
                       40 |cos gamma| above; 0-360, vertical 0..180 step 5, horizontal step 15;
                       written with an LM-63-1995 header.
"""
from pathlib import Path

import numpy as np

from phongcl.ies import sample, write_ies

HERE = Path(__file__).resolve().parent


def narrow_spot(g, c):
    return 1200.0 * np.cos(np.radians(g)) ** 40


def oval_flood(g, c):
    cr = np.radians(c)
    a = 4.0 * np.cos(cr) ** 2 + 30.0 * np.sin(cr) ** 2
    return 600.0 * np.cos(np.radians(g)) ** a


def asymmetric_wash(g, c):
    gr, cr = np.radians(g), np.radians(c)
    down = 300.0 * np.maximum(np.cos(gr), 0.0) ** 2 * (1.0 + 0.8 * np.sin(gr) * np.cos(cr))
    return np.where(g <= 90.0, down, 40.0 * np.abs(np.cos(gr)))


FILES = {
    "narrow_spot.ies": (narrow_spot, np.concatenate([np.arange(0.0, 30.0, 0.5), np.arange(30.0, 90.01, 2.5)]),
                        np.array([0.0]), "LM-63-2002", "narrow spot, I = 1200 cos^40 gamma"),
    "oval_flood.ies": (oval_flood, np.arange(0.0, 90.01, 2.5), np.arange(0.0, 90.01, 10.0), "LM-63-2002",
                       "oval flood, I = 600 cos^a gamma, a = 4 cos^2 C + 30 sin^2 C"),
    "asymmetric_wash.ies": (asymmetric_wash, np.arange(0.0, 180.01, 5.0), np.arange(0.0, 360.01, 15.0),
                            "LM-63-1995", "asymmetric wash with uplight"),
}


def write_all(folder: Path = HERE) -> list[Path]:
    out = []
    for name, (formula, vertical, horizontal, version, title) in FILES.items():
        keywords = {"TEST": "phongcl synthetic photometry", "MANUFAC": "phongcl (generated, scenes/ies/make_ies.py)",
                    "LUMINAIRE": title, "ISSUEDATE": "2024-01-01"}
        write_ies(folder / name, vertical, horizontal, sample(formula, vertical, horizontal), keywords=keywords,
                  version=version)
        out.append(folder / name)
    return out


if __name__ == "__main__":
    for path in write_all():
        print(f"wrote {path}")
