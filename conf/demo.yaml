# simstairs demo: scene -> small D455 dataset -> view -> modeling (schema: simstairs.apps.demo.DemoConfig)
out: demo
seed: 0
n: 8
workers: 1
segmenter: baseline
sensor_preset: d455
progress: true
