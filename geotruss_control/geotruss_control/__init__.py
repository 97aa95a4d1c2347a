"""GeoTrussRover controller: contact-phase sequencer and QP tracking controller."""
