"""Networks: the neural time field."""

from pc_drake.model.time_field import TimeField, TimeFieldConfig

__all__ = ["TimeField", "TimeFieldConfig"]
