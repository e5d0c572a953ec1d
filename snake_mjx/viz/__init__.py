"""Pictures of results: matplotlib plots (`plots`) and MuJoCo-rendered videos (`video`)."""
