# The VFP on the Ariadne cables dataset's annotation convention (benchmarks/vfp_real.py
# --config): its hand-annotated centrelines, clicked about every 17 px, stop short of a cut
# cable end's tip by a median 1.8 cable widths (`annotation_end_offset` in the results,
# measured in the photos independently of the VFP). Point N is placed that far inside the
# visible tip instead of the product's 0.5 widths (where the outline's medial axis ends, the
# convention of drawn and simulated cables). Nothing else differs from the defaults.
far_end_inset_widths: 1.8
