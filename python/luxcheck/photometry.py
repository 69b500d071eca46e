"""Photometric maths on numpy arrays and scalars (luxcheck::photometry).

Upper-hemisphere illuminance and absolute luminance calibration of equirectangular panoramas
(Lagarde 2016), under luxcheck's names (with ``method=``) and colour-hdri's
(``*_Lagarde2016``); the ISO 12232:2019 digital-still-camera exposure model, EV100, the
Lagarde & de Rousiers 2014 exposure scale and the ISO 2720 meter equations under colour-hdri's
names, argument order and defaults. Scalars in, scalars out (no broadcasting over arrays).
"""

from ._luxcheck import (
    absolute_luminance_calibration,
    absolute_luminance_calibration_Lagarde2016,
    arithmetic_mean_focal_plane_exposure,
    average_illuminance,
    average_luminance,
    exposure_index_values,
    exposure_multipliers,
    exposure_value_100,
    exposure_value_to_illuminance,
    exposure_value_to_luminance,
    focal_plane_exposure,
    illuminance_to_exposure_value,
    image_distance,
    luminance_to_exposure_value,
    luminance_weights,
    photometric_exposure_scale_factor_Lagarde2014,
    q_factor,
    saturation_based_speed_focal_plane_exposure,
    saturation_luminance,
    upper_hemisphere_illuminance,
    upper_hemisphere_illuminance_Lagarde2016,
)

__all__ = [
    "absolute_luminance_calibration",
    "absolute_luminance_calibration_Lagarde2016",
    "arithmetic_mean_focal_plane_exposure",
    "average_illuminance",
    "average_luminance",
    "exposure_index_values",
    "exposure_multipliers",
    "exposure_value_100",
    "exposure_value_to_illuminance",
    "exposure_value_to_luminance",
    "focal_plane_exposure",
    "illuminance_to_exposure_value",
    "image_distance",
    "luminance_to_exposure_value",
    "luminance_weights",
    "photometric_exposure_scale_factor_Lagarde2014",
    "q_factor",
    "saturation_based_speed_focal_plane_exposure",
    "saturation_luminance",
    "upper_hemisphere_illuminance",
    "upper_hemisphere_illuminance_Lagarde2016",
]
