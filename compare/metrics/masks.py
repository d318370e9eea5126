"""Region masks from the renderers' ``object_id`` images.

A pixel's ``object_id`` is the index of the object seen at its centre, -1 for background
(compare/core/result.py). The masks, from both images at once:

=============  ==============================================================================
``all``        every pixel finite in both images
``silhouette`` within one pixel (8-neighbourhood) of a coverage boundary, i.e. an ``object_id``
               change (object/background or object/object), in *either* image
``interior``   covered in both images, not silhouette
``background`` uncovered in both images, not silhouette
``object_<k>`` ``object_id == k`` in both images, not silhouette
=============  ==============================================================================

Every mask excludes pixels that are non-finite in either image (they are counted elsewhere).
A pixel covered in one image and not in the other is always next to a boundary of one of them
unless the images disagree over a whole region; such pixels are in ``all`` only.
"""

from __future__ import annotations

import numpy as np

from compare.core.errors import InputError


def boundary_band(object_id: np.ndarray) -> np.ndarray:
    """Pixels within one pixel (8-neighbourhood) of an ``object_id`` change.

    Parameters
    ----------
    object_id
        (H, W) integer object index, -1 = background.

    Returns
    -------
    numpy.ndarray
        (H, W) bool, True where the 3x3 neighbourhood (clipped at the image border) holds more
        than one id. Both sides of every boundary are marked, so the band is 2 px wide.

    Examples
    --------
    >>> ids = np.full((1, 6), -1); ids[0, 3:] = 0
    >>> boundary_band(ids).astype(int)
    array([[0, 0, 1, 1, 0, 0]])
    """
    ids = np.asarray(object_id)
    H, W = ids.shape
    # Edge padding: outside the image repeats the border, so the image edge is no boundary.
    padded = np.pad(ids, 1, mode="edge")
    out = np.zeros((H, W), dtype=bool)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            if dy != 1 or dx != 1:
                out |= padded[dy:dy + H, dx:dx + W] != ids
    return out


def region_masks(reference_object_id: np.ndarray | None, test_object_id: np.ndarray | None,
                 valid: np.ndarray) -> dict[str, np.ndarray]:
    """Masks for pooling: ``all``, ``background``, ``interior``, ``silhouette`` and ``object_<k>``.

    Parameters
    ----------
    reference_object_id, test_object_id
        (H, W) integer ids (-1 background) of the two images, or None when unknown. If only one
        is given it serves for both; if neither, only ``all`` is returned.
    valid
        (H, W) bool, pixels finite in both images; every mask is restricted to it.

    Returns
    -------
    dict
        name -> (H, W) bool mask, in the order all, background, interior, silhouette, then
        ``object_<k>`` for every k ≥ 0 present in either image, ascending.
    """
    valid = np.asarray(valid, dtype=bool)
    masks = {"all": valid}
    if reference_object_id is None and test_object_id is None:
        return masks
    for name, ids in (("reference_object_id", reference_object_id), ("test_object_id", test_object_id)):
        if ids is not None:
            ids = np.asarray(ids)
            if ids.shape != valid.shape or ids.dtype.kind not in "iu":
                raise InputError(f"{name} must be an integer array of shape {valid.shape}, "
                                 f"got {ids.dtype} {ids.shape}")
    ref = np.asarray(reference_object_id if reference_object_id is not None else test_object_id)
    test = np.asarray(test_object_id if test_object_id is not None else reference_object_id)
    silhouette = (boundary_band(ref) | boundary_band(test)) & valid
    inside = valid & ~silhouette
    masks["background"] = inside & (ref < 0) & (test < 0)
    masks["interior"] = inside & (ref >= 0) & (test >= 0)
    masks["silhouette"] = silhouette
    same = ref == test
    for k in np.union1d(np.unique(ref[ref >= 0]), np.unique(test[test >= 0])):
        masks[f"object_{int(k)}"] = inside & same & (ref == k)
    return masks
