# Controllers without offline training select this trainer.
name: none
