"""The excitation blocks: their contract (``contract``), the track and seismic sources' blocks
(``source_blocks``) and the travelling ground under the approaches (``approach_ground``)."""
