"""A camera sensor's pixel-area integration, for frames rendered at a higher resolution.

Drake's VTK renderer colours each pixel by the surface at its centre, so an edge is a hard
step wherever it falls inside the pixel: an aliased frame places a cable's end or side only to
within a pixel. A real sensor integrates the light over each pixel's area, so a partly covered
pixel takes a mixed colour and the edge is located to a fraction of a pixel. `PixelAreaImage`
reproduces that: the scene is rendered at s times the resolution (focal length s f) and each
s x s block is averaged into one pixel.
"""

import cv2
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U


class PixelAreaImage(LeafSystem):
    """``color_image`` (ImageRgba8U, s W x s H px) -> ``color_image`` (W x H px), each output
    pixel the mean of its s x s block (rounded to the nearest level).

    .. pydrake_system::

        name: PixelAreaImage
        input_ports:
        - color_image
        output_ports:
        - color_image

    Args:
        width, height: the output frame's size W x H, px.
        samples: s >= 2, the rendered frame's samples per output pixel along each axis.
    """

    def __init__(self, width: int, height: int, samples: int):
        super().__init__()
        if samples < 2:
            raise ValueError(f"PixelAreaImage samples must be >= 2, got {samples}")
        self._size = (width, height)
        self._samples = samples
        self._input = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U(width * samples, height * samples))
        )
        self.DeclareAbstractOutputPort(
            "color_image", lambda: AbstractValue.Make(ImageRgba8U(width, height)), self._calc
        )

    def _calc(self, context, output):
        rendered = self._input.Eval(context)
        width, height = self._size
        s = self._samples
        if (rendered.width(), rendered.height()) != (width * s, height * s):
            raise ValueError(
                f"PixelAreaImage expects {width * s}x{height * s} px frames, got "
                f"{rendered.width()}x{rendered.height()}"
            )
        image = output.get_mutable_value()
        image.resize(width, height)
        # INTER_AREA with an integer factor is the exact block mean.
        image.mutable_data[:] = cv2.resize(
            np.asarray(rendered.data), self._size, interpolation=cv2.INTER_AREA
        ).reshape(height, width, 4)
