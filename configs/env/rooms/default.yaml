# The default furnished room: 6 m x 6 m, walls 2.6 m high with a ceiling, 15 pieces.
# Every surface carries a texture with texel grain, so no close-up is ever a flat blank frame.
# Brightness, not hue, is what a 42x42 greyscale view keeps, so every panel and piece is chosen
# for its grey level and pattern. Positions in metres, yaw in degrees, grey in [0, 1].
size: [6.0, 6.0]
wall_height: 2.6
panels_per_wall: 3
texture_seed: 7
floor: {pattern: tiles, grey: 0.45}
ceiling: {pattern: solid, grey: 0.85}
# one entry per wall panel, walls in order south (y-), east (x+), north (y+), west (x-)
panels:
  - {pattern: vstripes, grey: 0.8, period: 8}
  - {pattern: solid, grey: 0.25}
  - {pattern: checker, grey: 0.6, period: 6}
  - {pattern: hstripes, grey: 0.3, period: 5}
  - {pattern: gradient, grey: 0.9}
  - {pattern: dots, grey: 0.15, period: 10}
  - {pattern: solid, grey: 0.95}
  - {pattern: diagonal, grey: 0.5, period: 9}
  - {pattern: vstripes, grey: 0.2, period: 3}
  - {pattern: checker, grey: 0.35, period: 16}
  - {pattern: hstripes, grey: 0.75, period: 12}
  - {pattern: blocks, grey: 0.55, period: 4}
objects:
  - {name: shelf, kind: sdf, path: kiva_shelf/model.sdf, pos: [2.3, 2.3], yaw: 0}
  - {name: table_a, kind: table, path: table/table.urdf, pos: [-1.6, 1.9], yaw: 0}
  - {name: table_b, kind: table, path: table/table.urdf, pos: [1.0, -2.2], yaw: 90}
  - {name: r2d2, kind: urdf, path: r2d2.urdf, pos: [0.0, 1.0, 0.47], yaw: 30, grey: 0.85}
  - {name: teddy, kind: urdf, path: teddy_vhacd.urdf, pos: [-2.4, -0.6], yaw: 90, scale: 5.0, grey: 0.6}
  - {name: duck, kind: urdf, path: duck_vhacd.urdf, pos: [1.8, 1.0, 0.15], yaw: 200, scale: 5.0, grey: 0.9}
  - {name: ball, kind: urdf, path: soccerball.urdf, pos: [-0.6, -1.1, 0.15], scale: 0.3}
  - {name: cube_light, kind: urdf, path: cube.urdf, pos: [1.0, 0.0, 0.2], yaw: 20, scale: 0.4, grey: 0.95}
  - {name: cube_dark, kind: urdf, path: cube.urdf, pos: [-2.5, -2.5, 0.25], yaw: 10, scale: 0.5, grey: 0.1}
  - {name: sphere, kind: urdf, path: sphere2.urdf, pos: [-1.7, -2.1, 0.18], scale: 0.35, grey: 0.7}
  - {name: cabinet, kind: box, pos: [-2.7, 0.9], size: [0.5, 1.0, 1.6], grey: 0.12}
  - {name: sofa, kind: box, pos: [0.0, 2.65], size: [1.6, 0.6, 0.45], grey: 0.8}
  - {name: pillar, kind: cylinder, pos: [-1.0, 0.2], radius: 0.15, height: 2.6, grey: 0.98}
  - {name: bin, kind: cylinder, pos: [2.6, -1.2], radius: 0.2, height: 0.5, grey: 0.05}
  - {name: bookcase, kind: box, pos: [2.8, -0.3], size: [0.3, 1.2, 1.8], grey: 0.4, pattern: hstripes, period: 6}
