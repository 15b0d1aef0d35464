"""Where the map frame lies on Earth: map metres to WGS84 longitude/latitude.

A vineyard config may give a ``georeference``: the WGS84 latitude and longitude of the
map frame's origin and the compass heading of its x axis (degrees clockwise from
north; 90, the default, means x points east). :meth:`Georeference.to_wgs84` turns map
metres into ``(longitude, latitude)`` on the local tangent plane, with the WGS84
ellipsoid's meridian and prime-vertical radii at the origin: well under a centimetre
of error across a vineyard block (a few hundred metres).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = ["Georeference"]

_A = 6378137.0  # WGS84 semi-major axis (m)
_E2 = 6.69437999014e-3  # WGS84 first eccentricity squared


@dataclass(frozen=True)
class Georeference:
    """The map origin's ``latitude``/``longitude`` (degrees) and its x axis's compass ``heading_deg``."""

    latitude: float
    longitude: float
    heading_deg: float = 90.0

    def to_wgs84(self, x: float, y: float) -> tuple[float, float]:
        """Map metres -> ``(longitude, latitude)`` in degrees (GeoJSON's order)."""
        heading = math.radians(self.heading_deg)
        # x points along the heading, y 90 degrees to its left (counter-clockwise, as in the map)
        east = x * math.sin(heading) - y * math.cos(heading)
        north = x * math.cos(heading) + y * math.sin(heading)
        lat = math.radians(self.latitude)
        w = math.sqrt(1.0 - _E2 * math.sin(lat) ** 2)
        meridian = _A * (1.0 - _E2) / w**3
        prime_vertical = _A / w
        return (self.longitude + math.degrees(east / (prime_vertical * math.cos(lat))), self.latitude + math.degrees(north / meridian))

    def to_dict(self) -> dict[str, float]:
        return {"latitude": self.latitude, "longitude": self.longitude, "heading_deg": self.heading_deg}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Georeference:
        return cls(float(data["latitude"]), float(data["longitude"]), float(data.get("heading_deg", 90.0)))
