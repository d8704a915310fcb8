# Polished (mirror-finish) steel bore: bare iron conductor with a smooth GGX lobe and almost no diffuse part.
name: polished_steel
description: >
  Polished carbon or stainless steel, as in an electropolished or mechanically polished bore
  (Ra ~0.05-0.1 um): a smooth iron conductor (GGX alpha 0.05) with a trace of diffuse light from
  residual polishing compound and micro-scratches. Expect laser dots to be faint in the camera:
  most of their light leaves in the mirror direction.
model: conductor_blend
sources:
  jc1974: >
    P. B. Johnson and R. W. Christy, "Optical constants of transition metals: Ti, V, Cr, Mn, Fe,
    Co, Ni, and Pd", Phys. Rev. B 9, 5056-5070 (1974), doi:10.1103/PhysRevB.9.5056; the Fe n and k
    as tabulated in the refractiveindex.info database (CC0), file database/data/main/Fe/nk/Johnson.yml,
    shipped here as spectra/fe_johnson_christy_1974_{n,k}.spd (188-1937 nm, 49 points).
  walter2007: >
    B. Walter, S. R. Marschner, H. Li and K. E. Torrance, "Microfacet Models for Refraction through
    Rough Surfaces", Proc. Eurographics Symposium on Rendering 2007, pp. 195-206,
    doi:10.2312/EGWR/EGSR07/195-206: the GGX distribution; its width alpha takes the place of the
    Beckmann RMS slope (the paper compares the two distributions at equal alpha).
parameters:
  eta:
    file: spectra/fe_johnson_christy_1974_n.spd
    source: jc1974
    rgb: [2.9213, 2.9137, 2.5421]   # derived (D65/CIE 1931 -> linear sRGB), see README.md
  k:
    file: spectra/fe_johnson_christy_1974_k.spd
    source: jc1974
    rgb: [3.0731, 2.9338, 2.7465]   # derived
  alpha:
    value: 0.05
    source: >
      estimate: GGX alpha ~ RMS surface slope (walter2007); a polished steel surface (Ra ~0.05-0.1 um
      over ~2-5 um lateral correlation) has RMS slopes of 2-4 degrees, i.e. alpha ~0.035-0.07; 0.05
      is the middle. Not measured on a pipe.
  diffuse_weight:
    value: 0.01
    source: >
      estimate: a polished bore is almost purely specular; 1 % stands for residual compound and
      micro-scratches (a fifth of machined_steel's 5 %). Not measured.
  diffuse_reflectance:
    value: 0.3
    source: >
      estimate: grey residue, flat over 360-1000 nm, as in machined_steel. Not measured.
