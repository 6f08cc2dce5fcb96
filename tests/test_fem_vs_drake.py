"""Two formulations of the same pin-jointed structure: the nodal FEM (ch. 7.1, struts as very stiff bars)
and Drake's linearisation of rigid struts on joints plus the cable system."""

import numpy as np

from tensdrake import catalog
from tensdrake.diagrams.modes import multibody_modes
from tensdrake.fem import fem_modes


def test_s3_simplex_fem_and_drake_agree():
    m = catalog.load("s3-simplex")
    # bilateral cables: the cross-diagonal cables carry zero prestress (the author's table) and must act
    # in both directions in both models; the FEM struts carry the compression that balances the cables
    drake, eq = multibody_modes(m, bilateral=True)
    fem = fem_modes(m, strut_prestress="balance")
    f_drake = np.asarray(drake.frequencies_Hz)
    f_fem = np.sort(np.asarray(fem["frequencies_Hz"]))
    # Drake: 12 coordinates, 3 strut spins excluded -> 9 modes; FEM: 9 + 3 strut axial modes (> 30 kHz)
    assert drake.excluded_modes == 3 and len(f_drake) == 9
    assert len(f_fem) == 12 and f_fem[9] > 50 * f_fem[8]
    # The only modelling difference is the struts' axial stiffness (1e4 x the cables' in the FEM): the
    # lowest frequencies agree far inside the 1 % the issue asks for.
    assert np.allclose(f_fem[:9], f_drake, rtol=1e-2)
    assert np.abs(f_fem[:5] / f_drake[:5] - 1).max() < 1e-3
