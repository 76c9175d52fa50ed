# simstairs view: PNG of one sample (schema: simstairs.apps.view.ViewConfig)
path: dataset
index: 0
out: ""
