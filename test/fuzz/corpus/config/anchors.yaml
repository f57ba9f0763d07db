base: &b {x: 1, y: [1, 2]}
other:
  <<: *b
  z: 'q'
list: [*b, *b]
