"""RGB-D frame -> point cloud -> orthographic render -> masks -> polygons -> SE(2) poses."""
