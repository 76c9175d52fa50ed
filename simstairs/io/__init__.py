"""Files from and for the outside world: point clouds and depth images in other tools' formats.

    from simstairs.io import read_cloud
    cloud = read_cloud("frame.pcd", up=[0, 0, 1])   # -> InputCloud

- `cloud`: `InputCloud` (what every reader returns), `ReadError` and the readers' shared checks;
- `readers`: `read_cloud`, the front door (dispatch on the suffix; our own shards and dataset
  folders too, through `simstairs.dataset`);
- `pcd`, `ply`, `txt`, `depth`: PCD v0.7, PLY, the paper's TXT, 16-bit PNG / .npy depth images;
- `files`: atomic writes, JSON, output-folder checks (used by every stage that writes).

Our own shard format, dataset folders and the generator are `simstairs.dataset`.
numpy only at import (pypcd4, plyfile and PIL are imported when a file needs them).
"""

from simstairs.io.cloud import InputCloud, ReadError
from simstairs.io.depth import attitude_to_up, read_depth_image
from simstairs.io.pcd import read_pcd, write_pcd
from simstairs.io.ply import read_ply
from simstairs.io.readers import read_cloud
from simstairs.io.txt import read_txt

__all__ = ["InputCloud", "ReadError", "attitude_to_up", "read_cloud", "read_depth_image",
           "read_pcd", "read_ply", "read_txt", "write_pcd"]
