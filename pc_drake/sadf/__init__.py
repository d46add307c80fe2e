"""The shape-aware distance field (SADF): learned, batched robot-to-environment distance."""

from pc_drake.sadf.field import ArticulatedSADF
from pc_drake.sadf.model import SADFConfig, SADFNet, ShapeEncoder
from pc_drake.sadf.shapes import LinkShape, farthest_points, link_shapes, sample_cloud
from pc_drake.sadf.train import SADFTrainConfig, default_sadf_path, load_sadf, train_sadf

__all__ = ["ArticulatedSADF", "SADFConfig", "SADFNet", "ShapeEncoder", "LinkShape", "link_shapes", "sample_cloud",
           "farthest_points", "SADFTrainConfig", "train_sadf", "load_sadf", "default_sadf_path"]
