# VfpConfig fields for frames the project renders (the fake station's front camera,
# `dlo-drake fake-station --camera`): a dark cable on a grey table beside light arms and tools,
# where the grey "background" segmentation is the one the rendered scenes are drawn for (the
# scenarios' `shape_source: !Camera` default). Real frames use the default `table`
# segmentation: start from `dlo-drake vfp-setup IMAGE`.
threshold_method: background
