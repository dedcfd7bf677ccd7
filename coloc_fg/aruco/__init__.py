"""Printed ArUco markers as the reference: cameras and their files, marker dictionaries and
layouts, OpenCV's detector, the camera's pose from the markers it sees, the mapping of
hand-placed markers, the calibration of the camera's offset from its corners (the
``graph_corners`` method, the markers mapped along), ChArUco camera calibration, printable
markers, and a recording's frames as a reference stream.

OpenCV is imported where it is used, so importing this package stays light.
"""
