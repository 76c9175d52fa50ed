# @package _global_
augment: []
