"""GeoTrussRover MuJoCo simulation bridge."""
