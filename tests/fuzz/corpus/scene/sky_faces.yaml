sky:
  faces: {pos_x: px.png, neg_x: nx.png, pos_y: py.png, neg_y: ny.png, pos_z: pz.png, neg_z: nz.png}
models: []
