"""Physical constants (SI). One place, so every formula uses the same Earth."""

#: Earth's gravitational parameter mu [m^3/s^2] (EGM96 / WGS-84 value).
MU_EARTH_M3_S2 = 3.986004418e14

#: Earth's equatorial radius [m] (WGS-84), the reference for every perigee *altitude*.
EARTH_RADIUS_M = 6378137.0

#: Altitude of the entry interface [m] used for re-entry figures.
ENTRY_INTERFACE_ALTITUDE_M = 120.0e3
