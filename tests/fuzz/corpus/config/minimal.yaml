environment: {plugin: meadow}
sensor: {plugin: virtual_firefly}
flow: {plugin: lucas_kanade}
controller: {plugin: hover_controller}
plant: {plugin: planar_body}
