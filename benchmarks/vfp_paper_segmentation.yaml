# The paper's segmentation on real photographs (benchmarks/vfp_real.py --config), beside the
# project's: the DLO by edge detection and morphology, as the paper's VFP does (Otsu's global
# threshold of a cable darker than the table, kept within 3 px of a Canny edge), and its
# centreline used to the skeleton's end (no cut before an object, no end placement). The
# marker, the path's ordering and the doubts are the project's.
threshold_method: otsu
edge_band_px: 3
cut_at_cable_end: false
place_far_end: false
