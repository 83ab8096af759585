"""The physical workplace: primitives with signed distances, surfaces, named items."""

from .items import (
    FURNITURE_OBSTACLE_FOR,
    OBJECT_OBSTACLE_FOR,
    Crate,
    Floor,
    HandledObject,
    Item,
    Obstacle,
    Seat,
    Shelf,
    Table,
    Workplace,
)
from .primitives import Box, Cylinder, Plane, Primitive, Sphere, rot_z
from .surfaces import Surface

__all__ = [
    "FURNITURE_OBSTACLE_FOR", "OBJECT_OBSTACLE_FOR", "Box", "Crate", "Cylinder", "Floor",
    "HandledObject", "Item", "Obstacle", "Plane", "Primitive", "Seat", "Shelf", "Sphere",
    "Surface", "Table", "Workplace", "rot_z",
]
