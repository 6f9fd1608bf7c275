<mujoco model="upsps"/>
