# An example Ray cluster launcher configuration (`ray up ray-cluster.yaml`) for running manifests
# on a few cloud machines. NOT tested here (this project's tests run multi-node clusters on one
# machine's loopback only); adapt provider, instance types and the wheel's location.
# Every node installs the same wheel (the package carries the rig and the built-in clips; the
# driver ships clip and mesh files to the workers), so the nodes need no checkout.
cluster_name: transition-pipeline
max_workers: 8
provider:
  type: aws
  region: eu-central-1
auth:
  ssh_user: ubuntu
available_node_types:
  head:
    resources: {}
    node_config:
      InstanceType: c7i.2xlarge
  worker:
    min_workers: 0
    max_workers: 8
    resources: {}
    node_config:
      InstanceType: c7i.4xlarge
head_node_type: head
file_mounts:  # the wheel `pip wheel --no-deps .` built, copied to every node
  /tmp/transition_pipeline-0.1.0-py3-none-any.whl: ./dist/transition_pipeline-0.1.0-py3-none-any.whl
# one Python, one package version, one MuJoCo and Ray version on every node (the driver
# refuses a node that differs); ray[default] on the head for `ray job submit`
setup_commands:
  - python3 -m venv ~/tp && ~/tp/bin/pip install -q "ray[default]==2.61.0"
  - ~/tp/bin/pip install -q /tmp/transition_pipeline-0.1.0-py3-none-any.whl
head_start_ray_commands:
  - ~/tp/bin/ray stop
  - ~/tp/bin/ray start --head --port=6379 --autoscaling-config=~/ray_bootstrap_config.yaml
worker_start_ray_commands:
  - ~/tp/bin/ray stop
  - ~/tp/bin/ray start --address=$RAY_HEAD_IP:6379
