<?xml version="1.0"?>
<!--
  Found by tests/crosscheck/random_urdfs.py (robot rand_39 of its default seed, reduced:
  side branches and inertials removed, the fixed joints between movable ones folded).
  A 6R arm whose axes 4, 5, 6 miss a common point by 3e-9 m (inside the closed-form
  classifier's tolerance), at a near-singular target (sigma_min of J_b = 1.1e-4).
  (Flags are written without their two leading dashes: XML comments cannot hold them.)

  chasles ik urdf=THIS base=l0 tip=l7 json pose=-0.45432190906309916,0.7053696120217984,-0.5441004625815716,-1.3626632397575484,0.049116247112946015,0.6296789101906208,0.7753012732678143,-0.8251171234809048,0.8894825446375009,0.3255121817956607,-0.32072203274459965,0.37254344075472956,0.0,0.0,0.0,1.0
    gives solver "analytic" (spherical_wrist_intersecting), converged true, 2 solutions:
      [2.5539, -2.1636, 2.5527, 1.0030, -0.7211, -2.4511]
      [0.1538, 2.4540, 2.5527, -1.5194, -0.5934, -3.1611]
  Two more solutions within the joint limits reach that pose (Pinocchio FK error
  4.5e-11 and 1.5e-10), found by solver=numeric from these seeds:
    seed=1.25,2.62,-1.23,-1.83,-2.17,-2.23: [1.24932, 2.62286, -1.22771, -1.82647, -2.16735, -2.22922]
    seed=1.25,2.62,-1.23,-1.89,-2.18,-2.30: [1.24932, 2.62286, -1.22771, -1.89397, -2.17637, -2.29603]
  With the wrist exact (axis 6 through the wrist centre) the closed form returns all four.
  Here it does produce both branches (exact, within the limits, residual 5.4e-9 m on the
  real chain), but the polish of host/src/offline.rs analytic_report (solve_numeric,
  restarts 0, restart_stalled false) stalls at 1.2e-9 > IK_TOLERANCE = 1e-9 after
  7 iterations, and the two branches are dropped.
-->
<robot name="repro">
  <link name="l0"/>
  <link name="l1"/>
  <link name="l2"/>
  <link name="l3"/>
  <link name="l4"/>
  <link name="l5"/>
  <link name="l6"/>
  <link name="l7"/>
  <joint name="j1_revo" type="revolute"><parent link="l0"/><child link="l1"/>
    <origin xyz="-0.2488585275790099 -0.23452680020261146 -0.11620011723863932" rpy="2.3192812296177894 0.2611564520041912 2.4253316388840647"/><axis xyz="0.45276288273567994 -0.3426639271184963 1.1712818038051491"/>
    <limit lower="-3.3940903538755474" upper="2.9800811612285374" effort="10" velocity="1"/></joint>
  <joint name="j2_revo" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.04396626786456405 -0.07625010325274229 0.23520455304694493" rpy="-1.4180318529118718 -1.3724926995378068 1.9861403393663648"/><axis xyz="0.5764909430489878 -0.781030811496678 -0.8829117960787677"/>
    <limit lower="-2.857402275235776" upper="2.7410096053650794" effort="10" velocity="1"/></joint>
  <joint name="j3_cont" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="-0.062100884100158155 0.30580396920869846 0.691067393896969" rpy="-2.3926463659137944 0.22684747477169115 2.360961060323396"/><axis xyz="-0.6957914670085955 -1.4934155744915307 0.014416593225516925"/></joint>
  <joint name="j6_revo" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="-0.017192253821494835 0.05121750149762161 0.43428978050902156" rpy="-0.028530573279400243 0.5957711547245628 1.2153317527717973"/><axis xyz="0.7987911895819596 -0.620497523520028 -1.17736418871252"/>
    <limit lower="-2.0321327339651782" upper="3.7317478607470953" effort="10" velocity="1"/></joint>
  <joint name="j7_revo" type="revolute"><parent link="l4"/><child link="l5"/>
    <origin xyz="0.16848118994964018 -0.05964151419500429 -0.1495038363783428" rpy="-2.334889036101755 0.1435916387493669 -1.3740469732824814"/><axis xyz="-0.8105896001391961 -1.6304057588680465 0.6762942428457962"/>
    <limit lower="-2.654595839600666" upper="2.3853381816067722" effort="10" velocity="1"/></joint>
  <joint name="j9_revo" type="revolute"><parent link="l5"/><child link="l6"/>
    <origin xyz="-0.2475258353287181 0.17822633506717528 -0.06132103119710647" rpy="-1.4905845281041725 -0.09317749647272572 0.5122021925227236"/><axis xyz="1.7512430891331519 -0.3975340552733435 -2.3126653303673974"/>
    <limit lower="-3.7411603759590175" upper="3.0769677359419" effort="10" velocity="1"/></joint>
  <joint name="j10_fixe" type="fixed"><parent link="l6"/><child link="l7"/>
    <origin xyz="-0.10981764671273234 -0.5799532106987978 0.38466770637636155" rpy="0.5093978368861319 -1.5707963267948966 -0.43918848957941176"/></joint>
</robot>
